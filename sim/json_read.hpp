// Reading JSON input with errors that name the file, the JSON path and what was expected.
// Used by the scene loader and the trajectory/sample readers.
#pragma once
#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <vector>

#include "sim/error.hpp"
#include "sim/vec3.hpp"

namespace sim::jr {

using json = nlohmann::json;

// A JSON value with the file it came from and its path ("/limbs/0/grid/layers").
struct Node {
  const json* j;
  const std::string* file;
  std::string path;

  [[noreturn]] void fail(const std::string& what) const { throw InputError(*file, path.empty() ? "/" : path, what); }
  bool has(const char* key) const { return j->is_object() && j->contains(key); }
  Node at(const char* key) const;                 // required member
  Node at(size_t i) const;                        // array element
  size_t size() const;                            // array length (fails if not an array)
  void require_object() const;
  // Fails on any member not in `allowed` (catches typos such as "stifness").
  void only(std::initializer_list<const char*> allowed) const;

  double number(double lo, double hi) const;      // finite, in [lo, hi]
  int64_t integer(int64_t lo, int64_t hi) const;
  bool boolean() const;
  std::string string() const;
  Vec3 vec3(double lo, double hi) const;          // [x, y, z]
  Quat quat() const;                              // [w, x, y, z], normalised; fails if far from unit
};

Node root(const json& j, const std::string& file);
// Parses text; a syntax error names the file, line and column; a key given twice in one object
// names its JSON path (JSON allows it and the last one would silently win: an error here).
json parse(const std::string& text, const std::string& file);

// The JSON path ("/limbs/0/dt_s") of the first key given twice in one object of `text`, or ""
// when there is none (or the text is not JSON: the parser reports that). No document is built.
std::string duplicate_key_path(const std::string& text);
// Throws InputError(file, path, ...) for a duplicate key (duplicate_key_path).
void require_unique_keys(const std::string& text, const std::string& file);

// Optional members with defaults.
double opt_number(const Node& n, const char* key, double def, double lo, double hi);
int64_t opt_integer(const Node& n, const char* key, int64_t def, int64_t lo, int64_t hi);
bool opt_bool(const Node& n, const char* key, bool def);
std::string opt_string(const Node& n, const char* key, const std::string& def);

}  // namespace sim::jr
