// Errors that name what was wrong with the input: the file, the field (JSON path, table, line) and
// what was expected. The command line turns an InputError into exit code 2.
#pragma once
#include <stdexcept>
#include <string>

namespace sim {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string field, const std::string& what)
      : std::runtime_error(format(file, field, what)), file_(std::move(file)), field_(std::move(field)) {}
  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }

 private:
  static std::string format(const std::string& file, const std::string& field, const std::string& what) {
    std::string s = file.empty() ? std::string("<input>") : file;
    if (!field.empty()) s += ": " + field;
    return s + ": " + what;
  }
  std::string file_, field_;
};

// A failure of the machine, not of the input: disk full, an I/O error, a recording's lock held by
// another writer, no memory. The command line turns it into exit code 5.
class EnvironmentError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace sim
