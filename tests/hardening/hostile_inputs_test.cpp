// The hostile-input suite (issue 15): crafted sessions, scenes, meshes, trajectories, live streams
// and arguments, each made by the test. Every case must exit with its documented code (DESIGN.md
// section 5: 1 usage, 2 bad input, 5 environment), name the file and the field in its message,
// not crash, finish within 10 s under a 1 GB address-space limit, and leave its input files'
// bytes unchanged (sha256 before and after).
#include <nlohmann/json.hpp>

#include <functional>

#include "hostile_helpers.hpp"

namespace {

using namespace hostile;
using json = nlohmann::json;

struct Case {
  std::string name;
  // Makes the inputs in `dir`; returns the staplesim arguments and fills `inputs` (files whose
  // bytes must not change) and `stdin_bytes`.
  std::function<std::vector<std::string>(const std::string& dir, std::vector<std::string>& inputs,
                                         std::string& stdin_bytes)>
      make;
  int code;
  std::vector<std::string> expect;  // substrings of stderr (the file, the field, the reason)
  std::vector<std::string> reject = {"$$$___magic___$$$", "Segmentation", "AddressSanitizer", "runtime error"};
};

// The shipped scene with absolute mesh paths, edited by `edit`.
std::string scene_text(const std::function<void(json&)>& edit = {}) {
  json j = json::parse(slurp(kScene));
  for (json& l : j["limbs"])
    if (l["mesh"].contains("file")) l["mesh"]["file"] = kSrc + "/sessions/" + l["mesh"]["file"].get<std::string>();
  if (edit) edit(j);
  return j.dump(2);
}

// A session case: a copy of the base session edited with SQL, then `verb` run on it.
Case session_case(const std::string& name, const std::string& statements, const std::vector<std::string>& expect,
                  const std::string& verb = "replay", int code = 2) {
  Case c;
  c.name = name;
  c.code = code;
  c.expect = expect;
  c.make = [statements, verb](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
    const std::string db = copy_of(base_session(), dir + "/s.db");
    sql(db, statements);
    inputs.push_back(db);
    if (verb == "export") return std::vector<std::string>{"export", db, "--time", "0.5", "--out", dir + "/m.obj"};
    if (verb == "render")
      return std::vector<std::string>{"render", db, "--out", dir + "/frames", "--fps", "2", "--size", "32x32",
                                      "--backend", "osmesa"};
    if (verb == "excerpt")
      return std::vector<std::string>{"excerpt", db, "--from", "0.2", "--to", "0.6", "--out", dir + "/x.db"};
    if (verb == "inspect") return std::vector<std::string>{"inspect", db};
    return std::vector<std::string>{"replay", db, "--jobs", "1"};
  };
  return c;
}

// A file with raw bytes handed to `verb`.
Case file_case(const std::string& name, const std::string& file_name, const std::string& bytes,
               const std::vector<std::string>& args_before_file, const std::vector<std::string>& args_after, int code,
               const std::vector<std::string>& expect) {
  Case c;
  c.name = name;
  c.code = code;
  c.expect = expect;
  c.make = [=](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
    const std::string f = dir + "/" + file_name;
    spit(f, bytes);
    inputs.push_back(f);
    std::vector<std::string> a = args_before_file;
    a.push_back(f);
    a.insert(a.end(), args_after.begin(), args_after.end());
    return a;
  };
  return c;
}

// A scene built from the shipped one, run for 10 steps.
Case scene_case(const std::string& name, const std::function<void(json&)>& edit, const std::vector<std::string>& expect,
                int code = 2) {
  Case c;
  c.name = name;
  c.code = code;
  c.expect = expect;
  c.make = [edit](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
    const std::string f = dir + "/scene.json";
    spit(f, scene_text(edit));
    inputs.push_back(f);
    return std::vector<std::string>{"run", "--scene", f, "--seconds", "0.01"};
  };
  return c;
}

// A scene whose limb A reads the mesh `mesh_name` with `bytes` (written in the test directory).
Case mesh_case(const std::string& name, const std::string& mesh_name, const std::string& bytes,
               const std::vector<std::string>& expect) {
  Case c;
  c.name = name;
  c.code = 2;
  c.expect = expect;
  c.make = [=](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
    const std::string m = dir + "/" + mesh_name;
    spit(m, bytes);
    inputs.push_back(m);
    const std::string f = dir + "/scene.json";
    spit(f, scene_text([&](json& j) { j["limbs"][0]["mesh"]["file"] = m; }));
    inputs.push_back(f);
    return std::vector<std::string>{"run", "--scene", f, "--seconds", "0.01"};
  };
  return c;
}

// A trajectory (JSON text) recorded with the shipped scene.
Case trajectory_case(const std::string& name, const std::string& text, const std::vector<std::string>& expect) {
  Case c;
  c.name = name;
  c.code = 2;
  c.expect = expect;
  c.make = [=](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
    const std::string t = dir + "/t.json";
    spit(t, text);
    inputs.push_back(t);
    return std::vector<std::string>{"record", "--scene", kScene, "--input", t, "--out", dir + "/o.db"};
  };
  return c;
}

// Arguments only (usage errors, exit 1, naming the option).
Case args_case(const std::string& name, const std::vector<std::string>& args, const std::vector<std::string>& expect,
               int code = 1) {
  Case c;
  c.name = name;
  c.code = code;
  c.expect = expect;
  c.make = [args](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
    std::vector<std::string> a;
    for (const std::string& s : args) {
      if (s == "@base") {
        const std::string db = copy_of(base_session(), dir + "/s.db");
        inputs.push_back(db);
        a.push_back(db);
      } else if (s == "@out") {
        a.push_back(dir + "/out.db");
      } else {
        a.push_back(s);
      }
    }
    return a;
  };
  return c;
}

// A live NDJSON stream on stdin (record --stdin): malformed lines are reported with the stream's
// name and line number, kept in rejected_samples and skipped; the recording succeeds (exit 0).
Case stream_case(const std::string& name, const std::string& stream, const std::vector<std::string>& expect,
                 int code = 0) {
  Case c;
  c.name = name;
  c.code = code;
  c.expect = expect;
  c.make = [stream](const std::string& dir, std::vector<std::string>&, std::string& stdin_bytes) {
    stdin_bytes = stream;
    return std::vector<std::string>{"record", "--scene", kScene, "--stdin", "--out", dir + "/live.db"};
  };
  return c;
}

const std::string kGoodLine = "{\"t_us\": 1000, \"tool\": \"forceps\", \"position_mm\": [-60, 0, 80]}\n";

std::string ply_header(const std::string& format, const std::string& counts_and_props) {
  return "ply\nformat " + format + " 1.0\n" + counts_and_props + "end_header\n";
}

std::string binary_stl(uint32_t declared, uint32_t actual) {
  std::string b(80, ' ');
  for (int k = 0; k < 4; ++k) b += static_cast<char>((declared >> (8 * k)) & 0xff);
  b += std::string(50 * actual, '\0');
  return b;
}

std::vector<Case> cases() {
  std::vector<Case> v;
  // ---- sessions: tables that disagree ----
  const std::string huge_count = "UPDATE hash_runs SET count = 4611686018427387904, hashes = x'' WHERE first_step = 0";
  v.push_back(session_case("hash_runs_huge_count_replay", huge_count, {"s.db", "hash_runs row first_step=0", "count"}));
  v.push_back(session_case("hash_runs_huge_count_export", huge_count, {"s.db", "hash_runs row first_step=0"}, "export"));
  v.push_back(session_case("hash_runs_huge_count_render", huge_count, {"s.db", "hash_runs row first_step=0"}, "render"));
  v.push_back(session_case("hash_runs_huge_count_excerpt", huge_count, {"s.db", "hash_runs row first_step=0"}, "excerpt"));
  v.push_back(session_case("hash_runs_huge_count_inspect", huge_count, {"s.db", "hash_runs row first_step=0"}, "inspect"));
  v.push_back(session_case("hash_runs_count_overflows_8x",
                           "UPDATE hash_runs SET count = 2305843009213693953 WHERE first_step = 0",
                           {"s.db", "hash_runs row first_step=0"}));
  v.push_back(session_case("hash_runs_first_step_near_max",
                           "UPDATE hash_runs SET first_step = 9223372036854775800 WHERE first_step = "
                           "(SELECT max(first_step) FROM hash_runs)",
                           {"s.db", "hash_runs row first_step=9223372036854775800"}));
  v.push_back(session_case("hash_runs_deleted", "DELETE FROM hash_runs", {"s.db", "hash_runs", "no hash", "meta.steps"}));
  v.push_back(session_case("hash_runs_gap",
                           "DELETE FROM hash_runs WHERE first_step = (SELECT first_step FROM hash_runs ORDER BY "
                           "first_step LIMIT 1 OFFSET 3)",
                           {"s.db", "hash_runs row", "have no hash"}));
  v.push_back(session_case("hash_runs_last_deleted",
                           "DELETE FROM hash_runs WHERE first_step = (SELECT max(first_step) FROM hash_runs)",
                           {"s.db", "hash_runs", "meta.steps is 1500"}));
  v.push_back(session_case("hash_runs_overlap",
                           "UPDATE hash_runs SET first_step = first_step - 10 WHERE first_step = (SELECT first_step "
                           "FROM hash_runs ORDER BY first_step LIMIT 1 OFFSET 2)",
                           {"s.db", "hash_runs row", "overlaps"}));
  v.push_back(session_case("hash_runs_count_text", "UPDATE hash_runs SET count = 'many' WHERE first_step = 0",
                           {"s.db", "hash_runs row first_step=0", "count is text"}));
  v.push_back(session_case("hash_runs_blob_text", "UPDATE hash_runs SET hashes = 'abcdefgh' WHERE first_step = 0",
                           {"s.db", "hash_runs row first_step=0", "hashes is text"}));
  v.push_back(session_case("hash_runs_short_blob",
                           "UPDATE hash_runs SET hashes = substr(hashes, 1, 16) WHERE first_step = 0",
                           {"s.db", "hash_runs row first_step=0", "bytes"}));
  v.push_back(session_case("meta_steps_negative", "UPDATE meta SET value = -5 WHERE key = 'steps'",
                           {"s.db", "meta.steps", "-5", "negative"}));
  v.push_back(session_case("meta_steps_int64_max", "UPDATE meta SET value = 9223372036854775807 WHERE key = 'steps'",
                           {"s.db", "meta.steps", "9223372036854775807"}));
  v.push_back(session_case("meta_steps_text", "UPDATE meta SET value = 'abc' WHERE key = 'steps'",
                           {"s.db", "meta.steps", "'abc' is not an integer"}));
  v.push_back(session_case("meta_steps_more_than_hashes", "UPDATE meta SET value = 2000 WHERE key = 'steps'",
                           {"s.db", "hash_runs", "meta.steps is 2000"}));
  v.push_back(session_case("meta_steps_missing", "DELETE FROM meta WHERE key = 'steps'", {"s.db", "meta.steps", "missing"}));
  v.push_back(session_case("meta_status_bogus", "UPDATE meta SET value = 'finished-ish' WHERE key = 'status'",
                           {"s.db", "meta.status", "finished-ish"}));
  v.push_back(session_case("meta_status_failed_empty", "UPDATE meta SET value = 'failed:' WHERE key = 'status'",
                           {"s.db", "meta.status"}));
  v.push_back(session_case("meta_dt_nan", "UPDATE meta SET value = 'nan' WHERE key = 'dt'", {"s.db", "meta.dt"}));
  v.push_back(session_case("meta_dt_huge", "UPDATE meta SET value = '1e300' WHERE key = 'dt'", {"s.db", "meta.dt"}));
  v.push_back(session_case("meta_checkpoint_interval_zero", "UPDATE meta SET value = 0 WHERE key = 'checkpoint_interval'",
                           {"s.db", "meta.checkpoint_interval"}));
  v.push_back(session_case("meta_count_samples_wrong",
                           "UPDATE meta SET value = value + 1 WHERE key = 'count_samples'",
                           {"s.db", "meta.count_samples", "table samples holds"}));
  v.push_back(session_case("meta_count_hashes_wrong", "UPDATE meta SET value = 7 WHERE key = 'count_hashes'",
                           {"s.db", "meta.count_hashes"}));
  v.push_back(session_case("samples_step_after_end",
                           "UPDATE samples SET step = 999999 WHERE step = (SELECT max(step) FROM samples)",
                           {"s.db", "samples row step=999999", "after the last recorded step"}));
  v.push_back(session_case("events_step_negative",
                           "INSERT INTO events(step, seq, kind, payload) VALUES (-3, 0, 'grasp', '{}')",
                           {"s.db", "events row step=-3", "before the first recorded step"}));
  v.push_back(session_case("rejected_step_far_after_end",
                           "INSERT INTO rejected_samples(step, seq, tool, raw, reason) VALUES (5000000, 0, '', 'x', 'y')",
                           {"s.db", "rejected_samples row step=5000000"}));
  v.push_back(session_case("samples_step_text", "UPDATE samples SET step = 'late' WHERE step = 100 AND seq = 0",
                           {"s.db", "samples"}));
  v.push_back(session_case("samples_time_before_end_min",
                           "UPDATE samples SET time_before_end_us = -9223372036854775808 WHERE step = 100",
                           {"s.db", "samples row step=100", "time_before_end_us"}));
  v.push_back(session_case("samples_time_before_end_max_export",
                           "UPDATE samples SET time_before_end_us = 9223372036854775807 WHERE step = 100",
                           {"s.db", "time_before_end_us"}, "export"));
  v.push_back(session_case("checkpoint_negative_step", "UPDATE checkpoints SET step = -1000 WHERE step = 1000",
                           {"s.db", "checkpoints row step=-1000"}));
  v.push_back(session_case("checkpoint_base_missing",
                           "UPDATE checkpoints SET base_step = 777 WHERE step = (SELECT max(step) FROM checkpoints)",
                           {"s.db", "checkpoints row step=", "base_step 777"}));
  v.push_back(session_case("checkpoint_size_huge", "UPDATE checkpoints SET size = 9223372036854775807 WHERE step = 0",
                           {"s.db", "checkpoints row step=0", "size"}));
  v.push_back(session_case("checkpoint_state_text", "UPDATE checkpoints SET state = 'zzz' WHERE step = 0",
                           {"s.db", "checkpoints row step=0", "state is text"}));
  v.push_back(session_case("tools_negative_id", "INSERT INTO tools(id, name) VALUES (-1, 'ghost')",
                           {"s.db", "tools row id=-1"}));
  v.push_back(session_case("scene_json_dup_key",
                           "UPDATE meta SET value = replace(value, '\"dt_s\"', '\"dt_s\": 0.002, \"dt_s\"') WHERE key = "
                           "'scene_json'",
                           {"s.db", "meta.scene_json", "/dt_s", "duplicate key"}));
  v.push_back(session_case("scene_json_grid_budget",
                           "UPDATE meta SET value = replace(replace(replace(value, '\"layers\": 20', '\"layers\": 1000'),"
                           " '\"particles_per_layer\": 20', '\"particles_per_layer\": 1000'), '\"rings\": 2', "
                           "'\"rings\": 16') WHERE key = 'scene_json'",
                           {"s.db", "meta.scene_json", "/limbs", "budget"}));
  v.push_back(session_case("header_application_id", "PRAGMA application_id = 42", {"s.db", "application_id"}));
  v.push_back(session_case("header_user_version_newer", "PRAGMA user_version = 99", {"s.db", "user_version", "newer"}));
  v.push_back(session_case("table_dropped", "DROP TABLE questionnaire", {"s.db", "questionnaire", "missing table"}));
  {
    Case c = session_case("status_recording_replays", "UPDATE meta SET value = 'recording' WHERE key = 'status'",
                          {"s.db", "status 'recording'", "verifying the 1500 steps"}, "replay", 0);
    v.push_back(c);
  }
  // ---- files that are not sessions ----
  v.push_back(file_case("session_empty_file", "e.db", "", {"replay"}, {}, 2, {"e.db", "empty file"}));
  v.push_back(file_case("session_not_sqlite", "t.db", std::string(4096, 'x'), {"replay"}, {}, 2, {"t.db", "not an SQLite"}));
  v.push_back(file_case("session_truncated", "tr.db", slurp(base_session()).substr(0, 8192), {"replay"}, {}, 2,
                        {"tr.db", "truncated"}));
  // ---- scenes ----
  v.push_back(file_case("scene_dup_key_dt", "dup.json",
                        "{\"staplesim_scene\": 1, \"name\": \"x\", \"dt_s\": 0.001, \"dt_s\": 0.002, \"limbs\": []}",
                        {"run", "--scene"}, {"--seconds", "0.01"}, 2, {"dup.json", "/dt_s", "duplicate key"}));
  v.push_back(scene_case("scene_dup_key_nested",
                         [](json& j) { j["limbs"][0]["grid"]["layers"] = 20; },  // (made duplicate below)
                         {"scene.json", "/limbs/0/grid/layers", "duplicate key"}));
  v.back().make = [](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
    std::string t = scene_text();
    const size_t at = t.find("\"layers\": 20");
    t.insert(at, "\"layers\": 30, ");
    const std::string f = dir + "/scene.json";
    spit(f, t);
    inputs.push_back(f);
    return std::vector<std::string>{"run", "--scene", f, "--seconds", "0.01"};
  };
  v.push_back(scene_case("scene_grid_budget",
                         [](json& j) {
                           j["limbs"][0]["grid"] = {{"layers", 1000}, {"particles_per_layer", 1000}, {"rings", 16}};
                         },
                         {"scene.json", "/limbs", "particles", "budget"}));
  v.push_back(scene_case("scene_xpbd_budget",
                         [](json& j) { j["integrator"] = {{"type", "xpbd"}, {"substeps", 10000}, {"iterations", 10000}}; },
                         {"scene.json", "/integrator", "substeps x iterations", "budget"}));
  v.push_back(file_case("scene_empty", "empty.json", "", {"run", "--scene"}, {"--seconds", "0.01"}, 2, {"empty.json"}));
  v.push_back(file_case("scene_not_json", "bad.json", "{\"staplesim_scene\": 1,,}", {"run", "--scene"},
                        {"--seconds", "0.01"}, 2, {"bad.json", "line 1"}));
  v.push_back(file_case("scene_nul_bytes", "nul.json", std::string(1000, '\0'), {"run", "--scene"}, {"--seconds", "0.01"},
                        2, {"nul.json"}));
  {
    Case c;
    c.name = "scene_dev_zero";
    c.code = 2;
    c.expect = {"/dev/zero", "character device", "regular file"};
    c.make = [](const std::string&, std::vector<std::string>&, std::string&) {
      return std::vector<std::string>{"run", "--scene", "/dev/zero", "--seconds", "0.01"};
    };
    v.push_back(c);
  }
  {
    Case c;
    c.name = "scene_fifo";
    c.code = 2;
    c.expect = {"scene.fifo", "FIFO"};
    c.make = [](const std::string& dir, std::vector<std::string>&, std::string&) {
      const std::string f = dir + "/scene.fifo";
      mkfifo(f.c_str(), 0644);
      return std::vector<std::string>{"run", "--scene", f, "--seconds", "0.01"};
    };
    v.push_back(c);
  }
  {
    Case c;
    c.name = "scene_sparse_huge";
    c.code = 2;
    c.expect = {"big.json", "budget"};
    c.make = [](const std::string& dir, std::vector<std::string>&, std::string&) {
      const std::string f = dir + "/big.json";
      const int fd = open(f.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (ftruncate(fd, off_t{300} << 20) != 0) ADD_FAILURE() << "ftruncate";
      close(fd);
      return std::vector<std::string>{"run", "--scene", f, "--seconds", "0.01"};
    };
    v.push_back(c);
  }
  // ---- meshes ----
  v.push_back(mesh_case("ply_ascii_1e9_vertices", "m.ply",
                        ply_header("ascii", "element vertex 1000000000\nproperty float x\nproperty float y\nproperty "
                                            "float z\nelement face 1\nproperty list uchar int vertex_indices\n") +
                            "0 0 0\n",
                        {"m.ply", "element \\\"vertex\\\"", "budget"}));
  v.back().expect = {"m.ply", "vertex", "budget"};
  v.push_back(mesh_case("ply_binary_lying_counts", "b.ply",
                        ply_header("binary_little_endian",
                                   "element vertex 16000000\nproperty float x\nproperty float y\nproperty float z\n"
                                   "element face 16000000\nproperty list uchar int vertex_indices\n") +
                            std::string(64, '\0'),
                        {"b.ply", "vertex", "bytes"}));
  v.push_back(mesh_case("ply_ascii_lying_counts", "a.ply",
                        ply_header("ascii", "element vertex 3000000\nproperty float x\nproperty float y\nproperty "
                                            "float z\n") + "0 0 0\n1 0 0\n",
                        {"a.ply", "vertex", "bytes"}));
  v.push_back(mesh_case("ply_no_end_header", "n.ply", "ply\nformat ascii 1.0\nelement vertex 3\n" + std::string(70000, ' '),
                        {"n.ply", "end_header"}));
  v.push_back(mesh_case("ply_count_not_number", "c.ply",
                        ply_header("ascii", "element vertex -7\nproperty float x\n") + "0\n", {"c.ply", "vertex"}));
  v.push_back(mesh_case("stl_binary_lying_count", "l.stl", binary_stl(1000000000u, 1), {"l.stl", "triangle", "budget"}));
  v.push_back(mesh_case("stl_binary_short", "s.stl", binary_stl(5000u, 2), {"s.stl", "triangle count", "bytes"}));
  v.push_back(mesh_case("stl_garbage_no_magic_name", "g.stl", "solid x\nfacet normal 0 0 1\n outer loop\nvertex a b c\n",
                        {"g.stl"}));
  v.push_back(mesh_case("obj_garbage", "g.obj", "v 1 2\nf 1 2 3 4 5 6\nzz\n", {"g.obj"}));
  v.push_back(mesh_case("obj_empty", "e.obj", "", {"e.obj", "empty"}));
  {
    Case c = mesh_case("mesh_dev_zero", "unused.obj", "", {"/dev/zero", "character device"});
    c.make = [](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
      const std::string f = dir + "/scene.json";
      spit(f, scene_text([](json& j) { j["limbs"][0]["mesh"]["file"] = "/dev/zero"; }));
      inputs.push_back(f);
      return std::vector<std::string>{"run", "--scene", f, "--seconds", "0.01"};
    };
    v.push_back(c);
  }
  {
    Case c = mesh_case("mesh_fifo", "unused.obj", "", {"mesh.obj", "FIFO", "/limbs/0/mesh/file"});
    c.make = [](const std::string& dir, std::vector<std::string>& inputs, std::string&) {
      const std::string m = dir + "/mesh.obj";
      mkfifo(m.c_str(), 0644);
      const std::string f = dir + "/scene.json";
      spit(f, scene_text([&](json& j) { j["limbs"][0]["mesh"]["file"] = m; }));
      inputs.push_back(f);
      return std::vector<std::string>{"run", "--scene", f, "--seconds", "0.01"};
    };
    v.push_back(c);
  }
  // ---- trajectories ----
  v.push_back(trajectory_case("trajectory_dup_key",
                              "{\"staplesim_trajectory\": 1, \"tools\": {\"forceps\": {\"keyframes\": [{\"t_s\": 0, "
                              "\"t_s\": 1, \"position_mm\": [0, 0, 80]}]}}}",
                              {"t.json", "/tools/forceps/keyframes/0/t_s", "duplicate key"}));
  v.push_back(trajectory_case("trajectory_keyframes_1e6_s_apart",
                              "{\"staplesim_trajectory\": 1, \"tools\": {\"forceps\": {\"keyframes\": [{\"t_s\": 0, "
                              "\"position_mm\": [0, 0, 80]}, {\"t_s\": 1000000, \"position_mm\": [0, 0, 80]}]}}}",
                              {"t.json", "/tools/forceps/keyframes/1/t_s", "budget"}));
  v.push_back(trajectory_case("trajectory_not_json", "[[[[", {"t.json"}));
  {
    Case c;
    c.name = "trajectory_dev_zero";
    c.code = 2;
    c.expect = {"/dev/zero", "character device"};
    c.make = [](const std::string& dir, std::vector<std::string>&, std::string&) {
      return std::vector<std::string>{"record", "--scene", kScene, "--input", "/dev/zero", "--out", dir + "/o.db"};
    };
    v.push_back(c);
  }
  {
    Case c;
    c.name = "trajectory_fifo";
    c.code = 2;
    c.expect = {"t.fifo", "FIFO"};
    c.make = [](const std::string& dir, std::vector<std::string>&, std::string&) {
      const std::string f = dir + "/t.fifo";
      mkfifo(f.c_str(), 0644);
      return std::vector<std::string>{"record", "--scene", kScene, "--input", f, "--out", dir + "/o.db"};
    };
    v.push_back(c);
  }
  // ---- live streams ----
  v.push_back(stream_case("stream_not_json", kGoodLine + "hello\n", {"<stdin>:2:", "not valid JSON"}));
  v.push_back(stream_case("stream_dup_key",
                          kGoodLine + "{\"t_us\": 2000, \"t_us\": 3000, \"tool\": \"forceps\", \"position_mm\": [0,0,80]}\n",
                          {"<stdin>:2:", "/t_us: duplicate key"}));
  v.push_back(stream_case("stream_invalid_utf8", kGoodLine + "{\"tool\": \"\xff\xfe\"}\n", {"<stdin>:2:"}));
  v.push_back(stream_case("stream_nan_spelled", kGoodLine + "{\"t_us\": 2000, \"tool\": \"forceps\", \"position_mm\": [NaN, 0, 0]}\n",
                          {"<stdin>:2:"}));
  v.push_back(stream_case("stream_huge_line", kGoodLine + std::string(3 << 20, '[') + "\n", {"<stdin>:2:", "longer than"}));
  v.push_back(stream_case("stream_no_newline_garbage", std::string(2 << 20, 'x'), {"<stdin>:1:", "longer than"}));
  v.push_back(stream_case("stream_time_jump", kGoodLine + "{\"t_us\": 9000000000000, \"tool\": \"forceps\", \"position_mm\": [0,0,80]}\n",
                          {"<stdin>:2:", "more than 60 s"}));
  v.push_back(stream_case("stream_negative_time", "{\"t_us\": -1, \"tool\": \"forceps\", \"position_mm\": [0,0,80]}\n",
                          {"<stdin>:1:", "t_us"}));
  v.push_back(stream_case("stream_nul_bytes", kGoodLine + std::string(100, '\0') + "\n", {"<stdin>:2:"}));
  v.push_back(stream_case("stream_deep_nesting", kGoodLine + std::string(100000, '[') + "\n", {"<stdin>:2:"}));
  v.push_back(stream_case("stream_deep_nesting_closed", kGoodLine + std::string(100000, '[') + std::string(100000, ']') + "\n",
                          {"<stdin>:2:"}));
  // ---- arguments ----
  for (const char* bad : {"-1", "nan", "inf", "1e400", "abc"})
    v.push_back(args_case(std::string("record_seconds_") + (bad[0] == '-' ? "negative" : bad[0] == '1' ? "overflow" : bad),
                          {"record", "--scene", kScene, "--input", kTrajectory, "--seconds", bad, "--out", "@out"},
                          {"--seconds", bad}));
  v.push_back(args_case("run_seconds_inf", {"run", "--scene", kScene, "--seconds", "inf"}, {"--seconds", "inf"}));
  v.push_back(args_case("export_time_nan", {"export", "@base", "--time", "nan", "--out", "x.obj"}, {"--time", "nan"}));
  v.push_back(args_case("render_from_inf", {"render", "@base", "--out", "frames", "--from", "inf"}, {"--from", "inf"}));
  v.push_back(args_case("render_to_negative", {"render", "@base", "--out", "frames", "--to", "-2"}, {"--to", "-2"}));
  v.push_back(args_case("excerpt_to_huge", {"excerpt", "@base", "--from", "0", "--to", "1e300", "--out", "@out"},
                        {"--to 1e+300", "outside the session"}));
  v.push_back(args_case("excerpt_to_after_end", {"excerpt", "@base", "--from", "0", "--to", "5000", "--out", "@out"},
                        {"outside the session", "holds t = 0.000 .. 1.500 s"}));
  v.push_back(args_case("replay_from_negative", {"replay", "@base", "--from", "-3"}, {"--from", "-3"}));
  return v;
}

class Hostile : public testing::TestWithParam<Case> {};

TEST_P(Hostile, ExitsWithItsCodeNamesTheFieldAndLeavesInputsUnchanged) {
  const Case& c = GetParam();
  const std::string dir = temp_dir(c.name);
  std::vector<std::string> inputs;
  std::string stdin_bytes;
  const std::vector<std::string> args = c.make(dir, inputs, stdin_bytes);
  std::vector<std::string> before;
  for (const std::string& f : inputs) before.push_back(sha256(f));
  const Result r = run(args, stdin_bytes);
  std::string cmd;
  for (const std::string& a : args) cmd += " " + a;
  SCOPED_TRACE("staplesim" + cmd + "\nstderr: " + r.err.substr(0, 2000));
  EXPECT_FALSE(r.timed_out) << "took more than " << kWallLimitS << " s";
  EXPECT_LT(r.seconds, kWallLimitS);
  EXPECT_EQ(r.code, c.code);
  for (const std::string& e : c.expect) EXPECT_NE(r.err.find(e), std::string::npos) << "stderr lacks \"" << e << "\"";
  for (const std::string& e : c.reject) EXPECT_EQ(r.err.find(e), std::string::npos) << "stderr has \"" << e << "\"";
  for (size_t i = 0; i < inputs.size(); ++i) EXPECT_EQ(sha256(inputs[i]), before[i]) << inputs[i] << " was changed";
  if (!testing::Test::HasFailure()) std::system(("rm -rf '" + dir + "'").c_str());
}

INSTANTIATE_TEST_SUITE_P(Suite, Hostile, testing::ValuesIn(cases()),
                         [](const testing::TestParamInfo<Case>& i) { return i.param.name; });

TEST(HostileSuite, HasAtLeastSixtyCases) { EXPECT_GE(cases().size(), 60u); }

}  // namespace
