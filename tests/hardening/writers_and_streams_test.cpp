// Concurrent writers (the recording's lock), environment failures (exit 5), malformed live lines
// in rejected_samples, and excerpts built from the project's own schema only (issue 15).
#include <nlohmann/json.hpp>

#include "live_process.hpp"

namespace {

using namespace hostile;

// The finding: a second `record --overwrite` on a file another recorder is still writing made both
// report success and the file held only the second session. Now the second is refused (exit 5)
// and the first one's session is complete and verifies.
TEST(RecordingLock, SecondWriterOnTheSamePathIsRefusedAndOverwriteNeverReplacesIt) {
  const std::string dir = temp_dir("lock");
  const std::string db = dir + "/s.db";
  LiveProcess first({"record", "--scene", kScene, "--stdin", "--out", db}, dir + "/first.err");
  ASSERT_TRUE(first.write(forceps_samples(0, 300000)));  // 0.3 s of samples, then the stream pauses
  ASSERT_TRUE(wait_for_file(db + ".lock", 10));
  for (const bool overwrite : {false, true}) {
    std::vector<std::string> args = {"record", "--scene", kScene, "--input", kTrajectory, "--seconds", "0.2", "--out", db};
    if (overwrite) args.push_back("--overwrite");
    const Result second = run(args);
    EXPECT_EQ(second.code, 5) << second.err;
    EXPECT_NE(second.err.find("s.db"), std::string::npos) << second.err;
    EXPECT_NE(second.err.find("being written by another recorder (process " + std::to_string(first.pid()) + ")"),
              std::string::npos)
        << second.err;
  }
  // Excerpt --overwrite onto the file being written: refused the same way.
  const std::string other = copy_of(base_session(), dir + "/other.db");
  const Result ex = run({"excerpt", other, "--from", "0", "--to", "0.5", "--out", db, "--overwrite"});
  EXPECT_EQ(ex.code, 5) << ex.err;
  ASSERT_TRUE(first.write(forceps_samples(300000, 600000)));
  first.close_stdin();
  EXPECT_EQ(first.wait(), 0) << slurp(dir + "/first.err");
  EXPECT_NE(access((db + ".lock").c_str(), F_OK), 0) << "the lock file is removed when the recorder finishes";
  // The file is the first recorder's session, whole: 0.6 s of forceps samples, completed, verified.
  EXPECT_EQ(sql_text(db, "SELECT value FROM meta WHERE key = 'status'"), "completed");
  EXPECT_EQ(sql_text(db, "SELECT count(*) FROM samples"), "600");
  const Result rep = run({"replay", db});
  EXPECT_EQ(rep.code, 0) << rep.err;
  // Once it is finished, an overwrite is allowed again.
  const Result again = run({"record", "--scene", kScene, "--input", kTrajectory, "--seconds", "0.1", "--out", db,
                            "--overwrite"});
  EXPECT_EQ(again.code, 0) << again.err;
}

// A killed recorder leaves its lock file behind, but not its lock: the next writer proceeds.
TEST(RecordingLock, StaleLockFileOfAKilledRecorderDoesNotBlock) {
  const std::string dir = temp_dir("stale");
  const std::string db = dir + "/s.db";
  {
    LiveProcess p({"record", "--scene", kScene, "--stdin", "--out", db}, dir + "/p.err");
    ASSERT_TRUE(p.write(forceps_samples(0, 100000)));
    ASSERT_TRUE(wait_for_file(db + ".lock", 10));
    p.kill9();
    p.wait();
  }
  EXPECT_EQ(access((db + ".lock").c_str(), F_OK), 0);
  const Result r = run({"record", "--scene", kScene, "--input", kTrajectory, "--seconds", "0.1", "--out", db,
                        "--overwrite"});
  EXPECT_EQ(r.code, 0) << r.err;
}

// Disk full (here: the file size limit, so writes fail with EFBIG/ENOSPC) is an environment
// failure, exit 5, not bad input; what was committed stays valid.
TEST(EnvironmentFailure, DiskFullWhileRecordingExitsFive) {
  const std::string dir = temp_dir("full");
  const std::string db = dir + "/s.db";
  // 1.6 MiB: the embedded meshes (0.91 MB of files + 0.30 MB of welded arrays) fit, the 60 s do not.
  const Result r = run({"record", "--scene", kScene, "--input", kTrajectory, "--out", db}, "", rlim_t{1600} << 10);
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_NE(r.err.find("environment failure"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("s.db"), std::string::npos) << r.err;
  EXPECT_EQ(sql_text(db, "PRAGMA integrity_check"), "ok");
  const Result rep = run({"replay", db});
  EXPECT_EQ(rep.code, 0) << "what was committed verifies: " << rep.err;
}

TEST(EnvironmentFailure, OutputDirectoryNotWritableIsNotBadInput) {
  // /sys refuses new files (EACCES), whoever runs the test (root included); the lock file beside
  // the session is the first thing created there.
  const Result r = run({"record", "--scene", kScene, "--input", kTrajectory, "--seconds", "0.1", "--out",
                        "/sys/staplesim-test.db"});
  EXPECT_EQ(r.code, 5) << r.err;
  EXPECT_NE(r.err.find("/sys/staplesim-test.db"), std::string::npos) << r.err;
}

// The finding: malformed live lines were reported on stderr but never reached rejected_samples.
TEST(LiveStream, MalformedLinesAreKeptEscapedAndBounded) {
  const std::string dir = temp_dir("malformed");
  const std::string db = dir + "/s.db";
  std::string stream = forceps_samples(0, 50000);
  stream += "this is not json\n";
  stream += "{\"t_us\": 51000, \"tool\": \"forceps\", \"tool\": \"stapler\", \"position_mm\": [0, 0, 80]}\n";
  stream += std::string("{\"t_us\": \xff\xfe\x01, \"tool\": \"x\\\\y\"}\n");
  stream += "{\"t_us\": 52000, \"tool\": \"forceps\", \"position_mm\": [0, 0, NaN]}\n";
  stream += std::string(2 << 20, 'z') + "\n";  // a 2 MiB line
  stream += forceps_samples(52000, 100000);
  stream += "{\"trailing\": true}\n";  // after the last sample: arrives after every step
  const Result r = run({"record", "--scene", kScene, "--stdin", "--out", db}, stream);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.err.find("<stdin>:"), std::string::npos) << "each line is still reported on stderr";
  EXPECT_EQ(sql_text(db, "SELECT count(*) FROM rejected_samples"), "6");
  const std::string raws = sql_text(db, "SELECT raw FROM rejected_samples ORDER BY step, seq");
  EXPECT_NE(raws.find("this is not json"), std::string::npos);
  EXPECT_NE(raws.find("\\xff\\xfe\\x01"), std::string::npos) << raws.substr(0, 500);
  EXPECT_NE(raws.find("x\\\\\\\\y"), std::string::npos) << "a backslash is escaped: " << raws.substr(0, 500);
  // The reader keeps 1 MiB of an overlong line, the session 4 KiB of that, saying how much there was.
  EXPECT_NE(raws.find("zzzz... (1048576 bytes)"), std::string::npos);
  EXPECT_NE(raws.find("{\"trailing\": true}"), std::string::npos);
  EXPECT_EQ(sql_text(db, "SELECT max(length(raw)) <= 4200 FROM rejected_samples"), "1");
  const std::string reasons = sql_text(db, "SELECT reason FROM rejected_samples ORDER BY step, seq");
  EXPECT_NE(reasons.find("/tool: duplicate key"), std::string::npos) << reasons;
  EXPECT_NE(reasons.find("longer than 1048576 bytes"), std::string::npos) << reasons;
  const Result rep = run({"replay", db});
  EXPECT_EQ(rep.code, 0) << rep.err;
}

// A stream that holds no sample at all ends before the first step: its lines were read by the
// last (empty) input call and used to be lost. They are kept at step = steps (0 here).
TEST(LiveStream, LinesReadAfterTheLastStepAreKept) {
  const std::string dir = temp_dir("only_malformed");
  const std::string db = dir + "/s.db";
  const Result r = run({"record", "--scene", kScene, "--stdin", "--out", db}, "garbage 1\n{\"t_us\": -4}\n[]\n");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(sql_text(db, "SELECT count(*) FROM rejected_samples"), "3");
  EXPECT_EQ(sql_text(db, "SELECT group_concat(step || ':' || seq) FROM rejected_samples"), "0:0,0:1,0:2");
  EXPECT_EQ(sql_text(db, "SELECT value FROM meta WHERE key = 'steps'"), "0");
  EXPECT_NE(r.out.find("3 rejected"), std::string::npos) << r.out;
  const Result rep = run({"replay", db});
  EXPECT_EQ(rep.code, 0) << rep.err;
}

// The finding: excerpt copied foreign views and triggers of its input into the "self-contained"
// output. Now the output's schema is exactly the project's schema.
TEST(Excerpt, OutputHasOnlyTheProjectsSchema) {
  const std::string dir = temp_dir("excerpt_schema");
  const std::string src = copy_of(base_session(), dir + "/src.db");
  const std::string clean = copy_of(base_session(), dir + "/clean.db");
  sql(src,
      "CREATE VIEW evil AS SELECT * FROM samples; "
      "CREATE TRIGGER evil_trigger AFTER INSERT ON events BEGIN DELETE FROM samples; END; "
      "CREATE TABLE extra(x); INSERT INTO extra VALUES (1); "
      "CREATE INDEX evil_index ON events(kind); "
      "DROP VIEW samples_full; CREATE VIEW samples_full AS SELECT 1 AS trap;");
  const std::string before = sha256(src);
  const Result r = run({"excerpt", src, "--from", "0.2", "--to", "1.0", "--out", dir + "/x.db"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(sha256(src), before);
  const Result c = run({"excerpt", clean, "--from", "0.2", "--to", "1.0", "--out", dir + "/y.db"});
  ASSERT_EQ(c.code, 0) << c.err;
  const std::string q = "SELECT type || ' ' || name || ' ' || coalesce(sql, '') FROM sqlite_schema ORDER BY name";
  EXPECT_EQ(sql_text(dir + "/x.db", q), sql_text(dir + "/y.db", q));
  EXPECT_EQ(sql_text(dir + "/x.db", "SELECT count(*) FROM sqlite_schema WHERE name LIKE 'evil%' OR name = 'extra'"), "0");
  EXPECT_NE(sql_text(dir + "/x.db", "SELECT sql FROM sqlite_schema WHERE name = 'samples_full'").find("device_time_us"),
            std::string::npos);
  const Result rep = run({"replay", dir + "/x.db"});
  EXPECT_EQ(rep.code, 0) << rep.err;
}

}  // namespace
