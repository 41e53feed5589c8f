// Verbs of the `staplesim` executable register themselves here: each cli/cmd_*.cpp (and bench/
// suite) defines a static Registrar, so adding a verb touches no other file.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace CLI {
class App;
}

namespace cli {

// Exit codes (DESIGN.md section 5).
enum Exit : int { kOk = 0, kUsage = 1, kBadInput = 2, kDiverged = 3, kUnstable = 4, kEnvironment = 5 };

// The largest time a command-line option may name (s): far beyond any session, small enough that
// time / dt is an exact step count (times are checked finite and in range before any conversion).
inline constexpr double kMaxTimeS = 1e7;

struct Command {
  std::string name;
  std::string help;
  // Adds the verb's options to `sub` and returns what to run once parsing succeeded.
  std::function<std::function<int()>(CLI::App& sub)> setup;
};

std::vector<Command>& registry();

struct Registrar {
  explicit Registrar(Command c) { registry().push_back(std::move(c)); }
};

}  // namespace cli
