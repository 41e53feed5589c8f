// A command-line time in seconds (--seconds, --time, --from, --to): a finite number in
// [0, kMaxTimeS]. "nan", "inf", "-1" or "1e400" are usage errors (exit 1) naming the option,
// never a silent default or an endless run.
#pragma once
#include <CLI/CLI.hpp>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <string>

#include "cli/command.hpp"

namespace cli {

inline CLI::Validator time_seconds() {
  return CLI::Validator(
      [](std::string& s) -> std::string {
        const char* b = s.c_str();
        char* e = nullptr;
        errno = 0;
        const double v = std::strtod(b, &e);
        if (s.empty() || e != b + s.size()) return "'" + s + "' is not a number of seconds";
        if (!std::isfinite(v) || errno == ERANGE) return "'" + s + "' is not a finite number of seconds";
        if (v < 0) return "'" + s + "' is negative; expected a time >= 0 s";
        if (v > kMaxTimeS) return "'" + s + "' is beyond " + std::to_string(static_cast<long long>(kMaxTimeS)) + " s";
        return {};
      },
      "SECONDS");
}

}  // namespace cli
