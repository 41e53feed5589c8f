// The `staplesim` executable: argument parsing, dispatch to the registered verbs, exit codes.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>
#include <map>
#include <new>

#include "cli/command.hpp"
#include "sim/error.hpp"

namespace cli {
std::vector<Command>& registry() {
  static std::vector<Command> r;
  return r;
}
}  // namespace cli

int main(int argc, char** argv) {
  CLI::App app{"staplesim: deterministic record/replay simulator of stapled side-to-side intestinal "
               "anastomosis (grid-linked particles, split and join; Qi & De 2023)"};
  app.set_version_flag("--version", std::string("staplesim ") + STAPLESIM_VERSION);
  app.require_subcommand(1);
  // Verbs in name order, whatever the link order of their files.
  std::map<std::string, const cli::Command*> by_name;
  for (const cli::Command& c : cli::registry()) by_name[c.name] = &c;
  std::map<CLI::App*, std::function<int()>> runners;
  std::vector<std::pair<CLI::App*, std::function<std::function<int()>(CLI::App&)>>> setups;
  for (const auto& [name, c] : by_name) {
    CLI::App* sub = app.add_subcommand(name, c->help);
    setups.emplace_back(sub, c->setup);
  }
  for (auto& [sub, setup] : setups) runners[sub] = setup(*sub);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? cli::kOk : cli::kUsage;
  }
  try {
    for (auto& [sub, run] : runners)
      if (sub->parsed()) return run();
  } catch (const sim::InputError& e) {
    std::fprintf(stderr, "staplesim: bad input: %s\n", e.what());
    return cli::kBadInput;
  } catch (const sim::EnvironmentError& e) {
    std::fprintf(stderr, "staplesim: environment failure: %s\n", e.what());
    return cli::kEnvironment;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "staplesim: environment failure: out of memory\n");
    return cli::kEnvironment;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "staplesim: error: %s\n", e.what());
    return cli::kBadInput;
  }
  return cli::kUsage;
}
