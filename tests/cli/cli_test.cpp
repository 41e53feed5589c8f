// End-to-end tests of the command line: help, exit codes, messages naming file and field.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli_helpers.hpp"

using clitest::kSrc;
using clitest::run;
using nlohmann::json;

TEST(Cli, HelpAndVersion) {
  const auto h = run("--help");
  EXPECT_EQ(h.code, 0);
  for (const char* verb : {"run", "mesh", "record", "replay", "render", "inspect", "bench", "demo"})
    EXPECT_NE(h.out.find(verb), std::string::npos) << verb;
  const auto v = run("--version");
  EXPECT_EQ(v.code, 0);
  EXPECT_NE(v.out.find("staplesim 0."), std::string::npos) << v.out;
  for (const char* verb : {"run", "record", "replay", "render", "inspect", "export", "excerpt", "bench", "demo"}) {
    const auto r = run(std::string(verb) + " --help");
    if (r.code == 1 && r.err.find("not found") != std::string::npos) continue;  // verb of a later issue
    EXPECT_EQ(r.code, 0) << verb << ": " << r.err;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << verb;
  }
}

TEST(Cli, ReplayHelpNamesJobs) {
  const auto r = run("replay --help");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("--jobs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("checkpoint segments"), std::string::npos) << r.out;
}

TEST(Cli, UsageErrorsExitOne) {
  EXPECT_EQ(run("").code, 1);
  EXPECT_EQ(run("no-such-verb").code, 1);
  EXPECT_EQ(run("run").code, 1);  // --scene missing
  EXPECT_EQ(run("run --scene " + kSrc + "/sessions/side_to_side.json --bogus").code, 1);
}

TEST(Cli, RunPrintsStepsHashAndTiming) {
  const auto r = run("run --scene " + kSrc + "/sessions/side_to_side.json --seconds 0.2 --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["steps"], 200);
  EXPECT_NEAR(j["simulated_s"].get<double>(), 0.2, 1e-12);
  EXPECT_EQ(j["final_hash"].get<std::string>().size(), 16u);
  EXPECT_GT(j["us_per_step"].get<double>(), 0);
  EXPECT_TRUE(j["stable"].get<bool>());
  // Deterministic: the same run gives the same final hash.
  const json j2 = json::parse(run("run --scene " + kSrc + "/sessions/side_to_side.json --seconds 0.2 --json").out);
  EXPECT_EQ(j["final_hash"], j2["final_hash"]);
  // Human output has the same facts.
  const auto t = run("run --scene " + kSrc + "/sessions/side_to_side.json --seconds 0.05");
  EXPECT_EQ(t.code, 0);
  EXPECT_NE(t.out.find("steps        50"), std::string::npos) << t.out;
}

TEST(Cli, BadSceneExitsTwoNamingFileAndField) {
  const std::string dir = testing::TempDir() + "/cli_bad";
  std::filesystem::create_directories(dir);
  json sc = json::parse(clitest::slurp(kSrc + "/sessions/side_to_side.json"));
  sc["limbs"][1]["grid"]["particles_per_layer"] = 2;
  sc["limbs"][0]["mesh"]["file"] = kSrc + "/sessions/meshes/limb_a.obj";
  sc["limbs"][1]["mesh"]["file"] = kSrc + "/sessions/meshes/limb_b.obj";
  const std::string path = dir + "/bad.json";
  std::ofstream(path) << sc.dump(2);
  const auto r = run("run --scene " + path + " --seconds 0.01");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/limbs/1/grid/particles_per_layer"), std::string::npos) << r.err;
}

TEST(Cli, InstabilityExitsFourNamingStepAndParticles) {
  const std::string dir = testing::TempDir() + "/cli_unstable";
  std::filesystem::create_directories(dir);
  json sc = json::parse(clitest::slurp(kSrc + "/sessions/side_to_side.json"));
  sc["integrator"] = {{"type", "symplectic_euler"}};
  for (auto& l : sc["limbs"]) {
    l["stretch"]["stiffness_N_per_m"] = 5000;
    l["mesh"]["file"] = kSrc + "/sessions/meshes/" + l["mesh"]["file"].get<std::string>().substr(7);
  }
  const std::string path = dir + "/stiff.json";
  std::ofstream(path) << sc.dump(2);
  const auto r = run("run --scene " + path + " --seconds 2");
  EXPECT_EQ(r.code, 4) << r.out << r.err;
  EXPECT_NE(r.err.find("instability at step"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("particles"), std::string::npos) << r.err;
}

TEST(Cli, MeshTubeWritesALoadableMesh) {
  const std::string out = testing::TempDir() + "/cli_tube.obj";
  const auto r = run("mesh tube --length-mm 80 --diameter-mm 20 --around 24 --along 16 --irregularity 0.5 --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(out));
  EXPECT_NE(r.out.find("768"), std::string::npos) << r.out;  // 2 * 24 * 16 triangles
}
