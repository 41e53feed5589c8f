#include "sim/json_read.hpp"

#include <cmath>
#include <set>

namespace sim::jr {

namespace {
const char* type_name(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::object: return "an object";
    case json::value_t::array: return "an array";
    case json::value_t::string: return "a string";
    case json::value_t::boolean: return "a boolean";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return "an integer";
    case json::value_t::number_float: return "a number";
    default: return "something else";
  }
}
std::string fmt(double v) {
  json j = v;
  return j.dump();
}
}  // namespace

Node root(const json& j, const std::string& file) { return Node{&j, &file, ""}; }

namespace {
// SAX handler that only tracks where it is and which keys each open object has seen.
class DuplicateKeyFinder final : public nlohmann::json_sax<json> {
 public:
  std::string found;  // JSON path of the first duplicate key

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override {
    value();
    stack_.push_back(Frame{true, {}, {}, 0});
    return true;
  }
  bool key(string_t& k) override {
    Frame& f = stack_.back();
    f.segment = escape(k);
    if (!f.keys.insert(k).second) {
      for (const Frame& g : stack_) found += "/" + g.segment;
      return false;  // stop: the first one is reported
    }
    return true;
  }
  bool end_object() override {
    stack_.pop_back();
    return true;
  }
  bool start_array(std::size_t) override {
    value();
    stack_.push_back(Frame{false, {}, {}, 0});
    return true;
  }
  bool end_array() override {
    stack_.pop_back();
    return true;
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }

 private:
  struct Frame {
    bool object;
    std::set<std::string> keys;
    std::string segment;  // the current member's key or element's index
    size_t next = 0;      // arrays: index of the next element
  };
  // A value starts: in an array it is the next element.
  bool value() {
    if (!stack_.empty() && !stack_.back().object) stack_.back().segment = std::to_string(stack_.back().next++);
    return true;
  }
  // JSON Pointer escaping (RFC 6901).
  static std::string escape(const std::string& k) {
    std::string out;
    for (char c : k) {
      if (c == '~') out += "~0";
      else if (c == '/') out += "~1";
      else out += c;
    }
    return out;
  }
  std::vector<Frame> stack_;
};
}  // namespace

std::string duplicate_key_path(const std::string& text) {
  DuplicateKeyFinder f;
  json::sax_parse(text, &f, json::input_format_t::json, false);
  return f.found;
}

void require_unique_keys(const std::string& text, const std::string& file) {
  const std::string path = duplicate_key_path(text);
  if (!path.empty())
    throw InputError(file, path,
                     "duplicate key: the member is given twice in one object (which value counts would be a guess: "
                     "remove one)");
}

json parse(const std::string& text, const std::string& file) {
  try {
    json j = json::parse(text);
    require_unique_keys(text, file);
    return j;
  } catch (const json::parse_error& e) {
    // nlohmann reports a byte offset; turn it into line:column for a person.
    size_t line = 1, col = 1;
    for (size_t i = 0; i < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
    }
    throw InputError(file, "line " + std::to_string(line) + ", column " + std::to_string(col),
                     std::string("not valid JSON (") + e.what() + ")");
  } catch (const json::exception& e) {
    // e.g. "number overflow parsing '1e400'": point at the first occurrence of the token.
    std::string where;
    const std::string msg = e.what();
    const size_t a = msg.find('\''), b = msg.rfind('\'');
    if (a != std::string::npos && b > a) {
      const size_t at = text.find(msg.substr(a + 1, b - a - 1));
      if (at != std::string::npos) {
        size_t line = 1, col = 1;
        for (size_t i = 0; i < at; ++i) {
          if (text[i] == '\n') { ++line; col = 1; } else { ++col; }
        }
        where = "line " + std::to_string(line) + ", column " + std::to_string(col);
      }
    }
    throw InputError(file, where, std::string("not usable JSON (") + e.what() + ")");
  }
}

void Node::require_object() const {
  if (!j->is_object()) fail(std::string("expected an object, found ") + type_name(*j));
}

Node Node::at(const char* key) const {
  require_object();
  auto it = j->find(key);
  if (it == j->end()) fail(std::string("missing required member \"") + key + "\"");
  return Node{&*it, file, path + "/" + key};
}

Node Node::at(size_t i) const {
  if (!j->is_array() || i >= j->size()) fail("expected an array with an element " + std::to_string(i));
  return Node{&(*j)[i], file, path + "/" + std::to_string(i)};
}

size_t Node::size() const {
  if (!j->is_array()) fail(std::string("expected an array, found ") + type_name(*j));
  return j->size();
}

void Node::only(std::initializer_list<const char*> allowed) const {
  require_object();
  std::set<std::string> ok;
  for (const char* a : allowed) ok.insert(a);
  for (auto it = j->begin(); it != j->end(); ++it)
    if (!ok.count(it.key())) {
      std::string list;
      for (const std::string& a : ok) list += (list.empty() ? "" : ", ") + a;
      Node{&*it, file, path + "/" + it.key()}.fail("unknown member (expected one of: " + list + ")");
    }
}

double Node::number(double lo, double hi) const {
  if (!j->is_number()) fail(std::string("expected a number, found ") + type_name(*j));
  const double v = j->get<double>();
  if (!std::isfinite(v)) fail("expected a finite number");
  if (v < lo || v > hi) fail("expected a number in [" + fmt(lo) + ", " + fmt(hi) + "], found " + fmt(v));
  return v;
}

int64_t Node::integer(int64_t lo, int64_t hi) const {
  if (!j->is_number_integer()) fail(std::string("expected an integer, found ") + type_name(*j));
  const int64_t v = j->get<int64_t>();
  if (v < lo || v > hi)
    fail("expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], found " +
         std::to_string(v));
  return v;
}

bool Node::boolean() const {
  if (!j->is_boolean()) fail(std::string("expected true or false, found ") + type_name(*j));
  return j->get<bool>();
}

std::string Node::string() const {
  if (!j->is_string()) fail(std::string("expected a string, found ") + type_name(*j));
  return j->get<std::string>();
}

Vec3 Node::vec3(double lo, double hi) const {
  if (!j->is_array() || j->size() != 3) fail("expected an array of 3 numbers");
  return {at(size_t{0}).number(lo, hi), at(1).number(lo, hi), at(2).number(lo, hi)};
}

Quat Node::quat() const {
  if (!j->is_array() || j->size() != 4) fail("expected a quaternion [w, x, y, z] of 4 numbers");
  Quat q{at(size_t{0}).number(-2, 2), at(1).number(-2, 2), at(2).number(-2, 2), at(3).number(-2, 2)};
  const double n = qnorm(q);
  if (n < 0.99 || n > 1.01) fail("expected a unit quaternion [w, x, y, z], its norm is " + fmt(n));
  return qnormalized(q);
}

double opt_number(const Node& n, const char* key, double def, double lo, double hi) {
  return n.has(key) ? n.at(key).number(lo, hi) : def;
}
int64_t opt_integer(const Node& n, const char* key, int64_t def, int64_t lo, int64_t hi) {
  return n.has(key) ? n.at(key).integer(lo, hi) : def;
}
bool opt_bool(const Node& n, const char* key, bool def) { return n.has(key) ? n.at(key).boolean() : def; }
std::string opt_string(const Node& n, const char* key, const std::string& def) {
  return n.has(key) ? n.at(key).string() : def;
}

}  // namespace sim::jr
