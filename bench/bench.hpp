// Benchmark suites of `staplesim bench SUITE`. Each bench/*.cpp registers its suites with a static
// BenchRegistrar. A suite prints a human table to stdout, fills `json` with its numbers, and may
// append a section to bench/RESULTS.md (see bench/results_md.hpp).
#pragma once
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace bench {

struct Options {
  bool quick = false;            // smaller sweeps (used by tests of the benchmarks themselves)
  std::string results_md;        // if set, the suite appends/replaces its section in this file
  std::string out_dir = ".";     // where plots (SVG) go
};

struct Suite {
  std::string name;
  std::string help;
  std::function<int(const Options&, nlohmann::json& json)> run;
};

std::vector<Suite>& suites();

struct BenchRegistrar {
  explicit BenchRegistrar(Suite s) { suites().push_back(std::move(s)); }
};

// Machine description for results: CPU model, cores, compiler, flags, date (UTC).
nlohmann::json machine_info();

// Replaces the section "## <title>" (up to the next "## ") in a Markdown file, or appends it.
void write_results_section(const std::string& md_path, const std::string& title, const std::string& body);

}  // namespace bench
