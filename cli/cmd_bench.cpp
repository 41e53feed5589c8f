// staplesim bench SUITE: benchmarks; results are recorded in bench/RESULTS.md with --results.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>

#include "bench/bench.hpp"
#include "cli/command.hpp"

namespace {

struct BenchOptions {
  std::string suite, json_path, results;
  std::string out_dir = ".";
  bool quick = false;
};

int run(const BenchOptions& o) {
  for (const bench::Suite& s : bench::suites()) {
    if (s.name != o.suite) continue;
    nlohmann::json j;
    j["suite"] = s.name;
    j["machine"] = bench::machine_info();
    bench::Options opt;
    opt.quick = o.quick;
    opt.results_md = o.results;
    opt.out_dir = o.out_dir;
    const int rc = s.run(opt, j);
    if (!o.json_path.empty()) std::ofstream(o.json_path) << j.dump(2) << "\n";
    return rc;
  }
  std::fprintf(stderr, "staplesim bench: unknown suite \"%s\"; suites:", o.suite.c_str());
  for (const bench::Suite& s : bench::suites()) std::fprintf(stderr, " %s", s.name.c_str());
  std::fprintf(stderr, "\n");
  return cli::kUsage;
}

cli::Registrar reg({"bench", "run a benchmark suite (step, split-join, record, render, accuracy, stability, paper, peer)",
                    [](CLI::App& app) {
                      auto o = std::make_shared<BenchOptions>();
                      app.add_option("suite", o->suite, "suite name")->required();
                      app.add_option("--json", o->json_path, "write the numbers as JSON to this file");
                      app.add_option("--results", o->results,
                                     "replace this suite's section in a Markdown file (bench/RESULTS.md)");
                      app.add_option("--out-dir", o->out_dir, "where plots are written");
                      app.add_flag("--quick", o->quick, "smaller sweeps");
                      app.footer([] {
                        std::string s = "Suites:\n";
                        for (const bench::Suite& x : bench::suites()) s += "  " + x.name + "  " + x.help + "\n";
                        return s;
                      }());
                      return [o] { return run(*o); };
                    }});

}  // namespace
