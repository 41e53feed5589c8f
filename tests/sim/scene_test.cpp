// Scene files: every shipped scene passes the JSON Schema (checked with a real validator, Python's
// jsonschema) and loads; a set of bad scenes is rejected by the loader with the right JSON path, and
// by the schema too wherever the schema can express the rule.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sim/error.hpp"
#include "sim/scene.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string kSrc = STAPLESIM_SOURCE_DIR;

std::string slurp(const std::string& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs the validator on files; returns one verdict line per file.
std::vector<std::string> validate(const std::vector<std::string>& files) {
  std::string cmd = "/usr/bin/python3 " + kSrc + "/tests/tools/validate_json.py " + kSrc +
                    "/schemas/scene.schema.json";
  for (const auto& f : files) cmd += " '" + f + "'";
  FILE* p = popen(cmd.c_str(), "r");
  EXPECT_NE(p, nullptr);
  std::vector<std::string> lines;
  char buf[4096];
  while (p && fgets(buf, sizeof buf, p)) lines.emplace_back(buf);
  const int rc = p ? pclose(p) : -1;
  EXPECT_EQ(rc, 0) << "validator failed to run: " << cmd;
  return lines;
}

json base_scene() {
  return json::parse(R"({
    "staplesim_scene": 1, "name": "base", "dt_s": 0.001,
    "integrator": {"type": "symplectic_euler"},
    "table": {"height_mm": 0},
    "limbs": [
      {"name": "A", "mesh": {"tube": {"length_mm": 60, "diameter_mm": 20, "around": 16, "along": 12}},
       "position_mm": [0, 12, 12], "grid": {"layers": 10, "particles_per_layer": 12, "rings": 2},
       "mass_g": 10, "stretch": {"stiffness_N_per_m": 10}, "pinned_layers": [9]},
      {"name": "B", "mesh": {"tube": {"length_mm": 60, "diameter_mm": 20, "around": 16, "along": 12}},
       "position_mm": [0, -12, 12], "grid": {"layers": 10, "particles_per_layer": 12},
       "mass_g": 10, "stretch": {"stiffness_N_per_m": 10}}
    ],
    "tools": [{"name": "anvil", "kind": "stapler_anvil", "limb": "A", "start_position_mm": [-50, 12, 12]}]
  })");
}

}  // namespace

TEST(Scene, ShippedScenesPassTheSchemaAndLoad) {
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(kSrc + "/sessions"))
    if (e.path().extension() == ".json" && e.path().string().find("trajectory") == std::string::npos) {
      std::ifstream in(e.path());
      const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (text.find("\"staplesim_scene\"") != std::string::npos) files.push_back(e.path().string());  // not e.g. scoring.default.json
    }
  std::sort(files.begin(), files.end());
  ASSERT_FALSE(files.empty());
  const auto verdicts = validate(files);
  ASSERT_EQ(verdicts.size(), files.size());
  for (const auto& v : verdicts) EXPECT_EQ(v.rfind("ok ", 0), 0u) << v;
  for (const auto& f : files) {
    const sim::Scene sc = sim::load_scene(f);
    EXPECT_GE(sc.limbs.size(), 1u) << f;
    EXPECT_EQ(sc.rest_meshes.size(), sc.limbs.size());
  }
}

TEST(Scene, DefaultSceneHasThePaperConfiguration) {
  const sim::Scene sc = sim::load_scene(kSrc + "/sessions/side_to_side.json");
  EXPECT_DOUBLE_EQ(sc.dt, 0.001);
  ASSERT_EQ(sc.limbs.size(), 2u);
  for (size_t l = 0; l < 2; ++l) {
    EXPECT_EQ(sc.limbs[l].layers, 20);
    EXPECT_EQ(sc.limbs[l].per_layer, 20);
    // Ring 1 only: wall bending is carried by hinges from the wall material (issue 12), which
    // replace the paper's ring-2 chords (K = 2).
    EXPECT_EQ(sc.limbs[l].rings, 1);
    EXPECT_TRUE(sc.limbs[l].wall.present);
    const size_t tris = sc.rest_meshes[l].triangles.size();
    EXPECT_GE(tris, 5000u);
    EXPECT_LE(tris, 7000u);
    // Plausible small bowel: about 30 mm across, 100-150 mm long (mesh bounding box in the limb frame).
    double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
    for (const auto& p : sc.local_meshes[l].vertices)
      for (int k = 0; k < 3; ++k) { lo[k] = std::min(lo[k], p[k]); hi[k] = std::max(hi[k], p[k]); }
    EXPECT_NEAR(hi[0] - lo[0], 0.030, 0.003);
    EXPECT_GE(hi[2] - lo[2], 0.100);
    EXPECT_LE(hi[2] - lo[2], 0.150);
  }
  // The mesh bytes travel with the scene (sessions embed them).
  EXPECT_EQ(sc.mesh_blobs.size(), 2u);
}

TEST(Scene, BadScenesAreRejectedWithTheirJsonPath) {
  const json manifest = json::parse(slurp(kSrc + "/tests/data/bad_scenes.json"));
  const fs::path dir = fs::path(testing::TempDir()) / "bad_scenes";
  fs::create_directories(dir);
  std::vector<std::string> files;
  std::vector<json> cases;
  for (const json& c : manifest["cases"]) {
    json doc = base_scene();
    if (c.contains("remove")) doc.erase(c["remove"].get<std::string>().substr(1));
    if (c.contains("set"))
      for (auto it = c["set"].begin(); it != c["set"].end(); ++it) doc[json::json_pointer(it.key())] = it.value();
    const std::string path = (dir / ("case" + std::to_string(files.size()) + ".json")).string();
    std::string text = doc.dump(2);
    if (c.contains("text_replace")) {
      const std::string from = c["text_replace"][0], to = c["text_replace"][1];
      text.replace(text.find(from), from.size(), to);
    }
    std::ofstream(path) << text;
    files.push_back(path);
    cases.push_back(c);
  }
  const auto verdicts = validate(files);
  ASSERT_EQ(verdicts.size(), files.size());
  for (size_t i = 0; i < files.size(); ++i) {
    const json& c = cases[i];
    SCOPED_TRACE(c["name"].get<std::string>());
    std::string field;
    try {
      sim::load_scene(files[i]);
      ADD_FAILURE() << "loader accepted a bad scene";
    } catch (const sim::InputError& e) {
      field = e.field();
      EXPECT_EQ(e.file(), files[i]);
      EXPECT_NE(std::string(e.what()).find(files[i]), std::string::npos) << e.what();
    }
    const std::string want = c["path"];
    if (!want.empty() && want.back() == '*')
      EXPECT_EQ(field.rfind(want.substr(0, want.size() - 1), 0), 0u) << field;
    else
      EXPECT_EQ(field, want);
    const bool schema_rejects = verdicts[i].rfind("invalid ", 0) == 0;
    EXPECT_EQ(schema_rejects, c["schema"].get<bool>()) << verdicts[i];
  }
  // The base itself is valid for both.
  const std::string ok = (dir / "base.json").string();
  std::ofstream(ok) << base_scene().dump(2);
  EXPECT_EQ(validate({ok}).at(0).rfind("ok ", 0), 0u);
  EXPECT_NO_THROW(sim::load_scene(ok));
}

TEST(Scene, SyntaxErrorNamesLineAndColumn) {
  try {
    sim::parse_scene("{\n  \"staplesim_scene\": 1,\n  \"name\": oops\n}", "broken.json", ".");
    FAIL();
  } catch (const sim::InputError& e) {
    EXPECT_EQ(e.file(), "broken.json");
    EXPECT_EQ(e.field().rfind("line 3", 0), 0u) << e.field();
  }
}
