#include "bench/bench.hpp"

#include <ctime>
#include <fstream>
#include <sstream>
#include <thread>

#include "sim/build_info_gen.hpp"

namespace bench {

std::vector<Suite>& suites() {
  static std::vector<Suite> s;
  return s;
}

nlohmann::json machine_info() {
  nlohmann::json j;
  std::ifstream cpu("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpu, line))
    if (line.rfind("model name", 0) == 0) {
      j["cpu"] = line.substr(line.find(':') + 2);
      break;
    }
  j["hardware_threads"] = std::thread::hardware_concurrency();
  j["compiler"] = STAPLESIM_BUILD_COMPILER;
  j["build_type"] = STAPLESIM_BUILD_TYPE;
  j["flags"] = STAPLESIM_BUILD_FLAGS;
  char date[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", std::gmtime(&now));
  j["date"] = date;
  return j;
}

void write_results_section(const std::string& md_path, const std::string& title, const std::string& body) {
  std::string text;
  {
    std::ifstream in(md_path);
    std::stringstream ss;
    ss << in.rdbuf();
    text = ss.str();
  }
  if (text.empty()) text = "# Benchmark results\n\nWritten by `staplesim bench SUITE --results bench/RESULTS.md`.\n";
  const std::string head = "## " + title + "\n";
  std::string section = head + "\n" + body;
  if (section.back() != '\n') section += '\n';
  section += '\n';
  const size_t a = text.find(head);
  if (a == std::string::npos) {
    if (text.back() != '\n') text += '\n';
    text += '\n' + section;
  } else {
    size_t b = text.find("\n## ", a + head.size());
    b = b == std::string::npos ? text.size() : b + 1;
    text.replace(a, b - a, section);
  }
  std::ofstream(md_path) << text;
}

}  // namespace bench
