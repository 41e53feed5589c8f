-- staplesim session database, format version 3 (DESIGN.md section 4).
--
-- One SQLite file per recorded session. It is the unit of exchange: it embeds the scene JSON and
-- the bytes of every mesh the scene names and the welded arrays the simulator built from them, so
-- the file alone rebuilds the run bit for bit, without the replaying machine's mesh importer. The
-- stock `sqlite3` shell reads it, e.g.
--   sqlite3 -readonly session.db "SELECT key, value FROM meta"
--   sqlite3 -readonly session.db "SELECT count(*) FROM samples"
--   sqlite3 -readonly session.db "SELECT * FROM samples_full WHERE step = 1234"
-- Tables are stored compactly (samples relative to their step, hashes packed per batch); the views
-- samples_full and hashes give them back as plain rows.
--
-- This text is the single source of the format: the build embeds it verbatim (CMake generates
-- record/session_schema.cpp in the build directory from this file) and the writer executes it to
-- create a session. The reader
-- applies it to an in-memory database to learn which tables and columns a valid file must have.
--
-- Identification: application_id 0x5354504C (ASCII 'STPL'); user_version = format version. A
-- reader refuses a file with another application_id or another user_version (version 1 was
-- written only by pre-release builds; version 2 had no limb_meshes and rebuilt the meshes through
-- the replaying machine's assimp: both are refused with a message saying what to do).
--
-- Writing (record::SessionWriter): WAL journal, synchronous = NORMAL, batched transactions (by
-- default one commit per 100 steps = 100 ms of simulated time at dt = 1 ms, and one after every
-- checkpoint and at the end). meta.status = 'recording' is committed before the first step.
-- record::Recorder runs the writer on its own thread: the simulation thread only copies each
-- step's rows (and the serialised checkpoint bytes) into a bounded queue (at most a few simulated
-- seconds; the simulation waits when it is full), the writer thread inserts, commits and encodes.
-- What is committed is therefore up to that queue behind the simulation, never ahead of it.
--   * The writer process killed (SIGKILL, crash): nothing committed is lost. The file and its -wal
--     hold every batch up to the last commit and meta.status stays 'recording'; the steps still in
--     the queue are lost.
--   * A write error on the writer thread (disk full, I/O): the open batch is rolled back, nothing
--     more is written (committed batches stay, status 'recording') and the error is raised on the
--     simulation thread by the next Recorder call.
--   * Power loss or OS crash: WAL + NORMAL does not fsync at each commit, so the last committed
--     batches (since the last WAL checkpoint) may be lost, but the database is never corrupt.
--   (synchronous = FULL would fsync every batch: ~10 fsyncs per simulated second for a guarantee
--   a training session does not need.)
-- When the session finishes, the writer checkpoints the WAL into the main file and switches the
-- file to journal_mode = DELETE, so a finished session is one self-contained file that opens
-- read-only without creating -wal/-shm files.
--
-- Conventions: integers are SQLite INTEGER (variable length, 0..8 bytes). 64-bit hashes and
-- digests are unsigned 64-bit values stored as the signed int64 with the same bits. Steps are the
-- simulator's integer step counts (t = step * dt). Tables keyed by step are written in key order.
--
-- Step numbering (as record::Recorder writes it): step k is the k-th call of World::step, from 0.
-- The samples, rejected_samples, events and hashes rows of step k are what that call consumed and
-- produced (hashes: the state after it). checkpoints.step is State::step of the stored state, i.e.
-- the number of steps taken: checkpoint s is the state after step s - 1 (0 = the initial state),
-- and a replay from it continues with step s.

PRAGMA application_id = 1398034508;  -- 0x5354504C, 'STPL'
PRAGMA user_version = 3;             -- format version

-- Everything about the session as key/value pairs (values TEXT or INTEGER, see each key).
--   format               'staplesim-session'
--   format_version       3 (INTEGER; equals user_version)
--   build_version        staplesim version of the recording build
--   build_compiler       compiler id and version
--   build_flags          compile flags of the determinism-relevant code
--   build_type           CMake build type
--   build_system         OS and processor of the build
--   build_cpu_features   CPU features of the recording machine, read at run time, space separated
--   build_simd_path      the SIMD path the recording build stepped on ('sse2', 'avx2' or 'scalar';
--                        sim/simd_path.hpp; every path gives the same bits); may be absent (older)
--   build_source_digest  16 hex digits of SHA-256 over the state-path sources (sim/) of the recording
--                        build (scripts/source_digest.cmake); may be absent (then unknown)
--   build_importer       the mesh importer of the recording build, 'assimp MAJOR.MINOR.PATCH (revision
--                        HEX)' (aiGetVersionMajor/Minor/Patch/Revision); informative only: a replay
--                        takes the meshes from limb_meshes and never imports (may be absent: unknown)
--   layout_hash          state serialisation/layout digest, '0x' + 16 hex digits
--   scene_name           scene name
--   scene_json           the exact scene JSON text the session was run with
--   seed                 session seed, unsigned decimal TEXT (may exceed int64)
--   dt                   time step in seconds, shortest round-trip decimal TEXT
--   dt_us                the time step in microseconds as the simulator uses it for its input
--                        windows (sim::step_end_time_us): INTEGER when whole (1000 at dt = 1 ms),
--                        else REAL; step k's window ends at end(k) = floor((k + 1) * dt_us)
--   integrator           integrator name
--   participant          participant id (may be empty)
--   cohort               cohort label, e.g. novice / intermediate / expert / synthetic (may be empty)
--   attempt              attempt number (INTEGER)
--   study                study id (may be empty; absent in files before issue 14 = empty)
--   experience           the participant's experience as given, e.g. 'PGY3', '40 anastomoses' (may be empty)
--   handedness           e.g. 'right', 'left', 'ambidextrous' (may be empty)
--   device               input device, e.g. 'Touch X' (may be empty)
--   synthetic            1 when the input was made by staplesim synth / synth-study (not a person), else 0
--                        (INTEGER; absent in files before issue 14 = 0)
--   questionnaire_instrument, questionnaire_version
--                        id and version of the instrument whose answers the questionnaire table holds
--                        (set by staplesim questionnaire; absent when no answers were attached)
--   checkpoint_interval  steps between checkpoints (INTEGER)
--   batch_steps          steps per committed batch (INTEGER)
--   status               'recording' | 'completed' | 'failed:<reason>'
--   started_utc          wall clock at creation, ISO 8601 UTC (not part of the simulated state)
--   finished_utc         wall clock at finish, ISO 8601 UTC (absent while recording)
--   steps                number of steps fully recorded, i.e. ended by the writer (INTEGER; updated
--                        at every commit)
--   count_samples, count_rejected_samples, count_events, count_hashes, count_checkpoints
--                        row counts at finish (INTEGER; absent while recording)
CREATE TABLE meta (
  key   TEXT PRIMARY KEY NOT NULL,  -- one of the keys above
  value                             -- TEXT or INTEGER
) WITHOUT ROWID;

-- Mesh files the scene names, embedded as they were read (provenance, excerpts, `sqlite3 ... writefile`).
-- A replay does not import them: it takes the welded arrays of limb_meshes.
CREATE TABLE meshes (
  path   TEXT PRIMARY KEY NOT NULL,  -- path as written in the scene JSON
  size   INTEGER NOT NULL,           -- length of bytes
  digest INTEGER NOT NULL,           -- sim::Hasher digest of bytes (64-bit); the shell's sha3(bytes) also works
  bytes  BLOB NOT NULL               -- the file's exact bytes
);

-- The mesh the simulator used for each limb whose mesh is a file (sim::Scene::local_meshes: imported,
-- triangulated, welded and scaled to metres, in the limb's frame), as exact doubles. A replay builds
-- the world from these arrays (sim::parse_scene_embedded); the importer is never called, so another
-- assimp version on the replaying machine cannot change the run. Generated tubes have no row.
CREATE TABLE limb_meshes (
  limb           INTEGER PRIMARY KEY,  -- index in the scene's limbs array
  path           TEXT NOT NULL REFERENCES meshes(path),  -- the mesh file as written in the scene
  vertex_count   INTEGER NOT NULL,     -- vertices in data
  triangle_count INTEGER NOT NULL,     -- triangles in data
  digest         INTEGER NOT NULL,     -- sim::Hasher digest of data (64-bit, as meshes.digest)
  data           BLOB NOT NULL         -- vertex_count x (x, y, z) float64 then triangle_count x (a, b, c)
                                       -- uint32 (0-based vertex indices), little endian (record/mesh_data.hpp)
);

-- Tool names, numbered in order of first appearance in samples (keeps samples rows small).
CREATE TABLE tools (
  id   INTEGER PRIMARY KEY,  -- 0, 1, 2 ...
  name TEXT NOT NULL UNIQUE  -- tool name as declared in the scene
);

-- Every haptic sample the simulator consumed (accepted), on the integer grid of
-- sim::QuantizedSample, so the stored values are exactly the ones the simulator used. One row per
-- sample (edit one with the shell and replay diverges at its step). Stored compactly: the device
-- time relative to the end of its step's input window (0 bytes for a sample on the window's end,
-- as a device at the step rate delivers them), and no applied flag (the last sample of its tool in
-- its step is the applied one). View samples_full gives the absolute time and the flag back.
CREATE TABLE samples (
  step           INTEGER NOT NULL,  -- step whose input frame held the sample
  seq            INTEGER NOT NULL,  -- arrival order within the step (shared with rejected_samples)
  tool           INTEGER NOT NULL REFERENCES tools(id),  -- tools.id of the tool it drives
  time_before_end_us INTEGER NOT NULL,  -- end(step) - device time (us, see meta.dt_us); >= 0 in window
  pos_x_um       INTEGER NOT NULL,  -- position x, micrometres, world frame
  pos_y_um       INTEGER NOT NULL,  -- position y, micrometres
  pos_z_um       INTEGER NOT NULL,  -- position z, micrometres
  quat_w         INTEGER NOT NULL,  -- orientation (unit quaternion) w, units of 1e-7
  quat_x         INTEGER NOT NULL,  -- quaternion x, units of 1e-7
  quat_y         INTEGER NOT NULL,  -- quaternion y, units of 1e-7
  quat_z         INTEGER NOT NULL,  -- quaternion z, units of 1e-7
  jaw            INTEGER NOT NULL,  -- jaw opening, units of 1e-4 (0 closed, 10000 open)
  buttons        INTEGER NOT NULL,  -- button bits (bit 0 = fire)
  PRIMARY KEY (step, seq)
) WITHOUT ROWID;

-- The samples as plain rows: the tool's name, the absolute device time (microseconds) and
-- applied = 1 for the last sample of its tool in its step (the one the simulator applied), else 0.
CREATE VIEW samples_full AS
  SELECT s.step, s.seq, s.tool, t.name AS tool_name,
         CAST((s.step + 1) * (SELECT value FROM meta WHERE key = 'dt_us') AS INTEGER) - s.time_before_end_us
           AS device_time_us,
         s.pos_x_um, s.pos_y_um, s.pos_z_um, s.quat_w, s.quat_x, s.quat_y, s.quat_z, s.jaw, s.buttons,
         s.seq = max(s.seq) OVER (PARTITION BY s.step, s.tool) AS applied
  FROM samples s JOIN tools t ON t.id = s.tool;

-- Every sample that was received and rejected, as received.
CREATE TABLE rejected_samples (
  step   INTEGER NOT NULL,  -- step during which it arrived
  seq    INTEGER NOT NULL,  -- arrival order within the step (shared with samples)
  tool   TEXT NOT NULL,     -- tool name as received ('' when absent)
  raw    TEXT NOT NULL,     -- the sample as received (e.g. its NDJSON line)
  reason TEXT NOT NULL,     -- why it was rejected
  PRIMARY KEY (step, seq)
);

-- What happened during the steps: grasp, insert, lock, fire, split, join, instability ...
CREATE TABLE events (
  step    INTEGER NOT NULL,  -- step during which it happened
  seq     INTEGER NOT NULL,  -- order within the step
  kind    TEXT NOT NULL,     -- event kind
  payload TEXT NOT NULL,     -- JSON object text (keys sorted)
  PRIMARY KEY (step, seq)
);

-- The state hash after every recorded step (sim::state_hash), packed: one row per run of
-- consecutive steps (the writer writes one per committed batch). View hashes gives one row per step.
CREATE TABLE hash_runs (
  first_step INTEGER PRIMARY KEY,  -- step of the first hash in the run
  count      INTEGER NOT NULL CHECK (count >= 1),  -- number of consecutive steps in the run
  hashes     BLOB NOT NULL,        -- count 64-bit hashes, each 8 bytes little-endian, in step order
  CHECK (length(hashes) = 8 * count)  -- one hash per step of the run
);

-- One row per step: step k and the hash of the state after it (signed int64 with the hash's bits).
CREATE VIEW hashes(step, hash) AS
  WITH RECURSIVE h(first_step, n, i, b) AS (
    SELECT first_step, count, 0, hashes FROM hash_runs
    UNION ALL
    SELECT first_step, n, i + 1, b FROM h WHERE i + 1 < n),
  hx(step, x) AS (SELECT first_step + i, hex(substr(b, 8 * i + 1, 8)) FROM h)
  SELECT step,
         (((instr('0123456789ABCDEF', substr(x, 1, 1)) - 1) * 16 + instr('0123456789ABCDEF', substr(x, 2, 1)) - 1) << 0) |
         (((instr('0123456789ABCDEF', substr(x, 3, 1)) - 1) * 16 + instr('0123456789ABCDEF', substr(x, 4, 1)) - 1) << 8) |
         (((instr('0123456789ABCDEF', substr(x, 5, 1)) - 1) * 16 + instr('0123456789ABCDEF', substr(x, 6, 1)) - 1) << 16) |
         (((instr('0123456789ABCDEF', substr(x, 7, 1)) - 1) * 16 + instr('0123456789ABCDEF', substr(x, 8, 1)) - 1) << 24) |
         (((instr('0123456789ABCDEF', substr(x, 9, 1)) - 1) * 16 + instr('0123456789ABCDEF', substr(x, 10, 1)) - 1) << 32) |
         (((instr('0123456789ABCDEF', substr(x, 11, 1)) - 1) * 16 + instr('0123456789ABCDEF', substr(x, 12, 1)) - 1) << 40) |
         (((instr('0123456789ABCDEF', substr(x, 13, 1)) - 1) * 16 + instr('0123456789ABCDEF', substr(x, 14, 1)) - 1) << 48) |
         (((instr('0123456789ABCDEF', substr(x, 15, 1)) - 1) * 16 + instr('0123456789ABCDEF', substr(x, 16, 1)) - 1) << 56)
  FROM hx;

-- Serialised states (sim::serialize_state) for seeking and for locating a divergence.
-- Encodings (the pipeline that turns the serialised bytes into `state`):
--   'raw'                 the bytes themselves
--   'zlib'                zlib stream of the bytes
--   'shuffle8+zlib'       bytes regrouped by position within 8-byte words (all first bytes, then all
--                         second bytes, ...; a trailing partial word stays last), then zlib
--   'xor+shuffle8+zlib'   the bytes XOR the decoded checkpoint at base_step (same length), then
--                         shuffle8 + zlib: parts of the state that did not change cost almost nothing
CREATE TABLE checkpoints (
  step      INTEGER PRIMARY KEY,  -- State::step of the stored state (steps taken; 0 = initial state)
  encoding  TEXT NOT NULL,        -- one of the encodings above
  base_step INTEGER REFERENCES checkpoints(step),  -- checkpoint the delta is against ('xor+...'), else NULL
  size      INTEGER NOT NULL,     -- length of the decoded serialised state, bytes
  digest    INTEGER NOT NULL,     -- sim::Hasher digest of the decoded bytes (64-bit)
  state     BLOB NOT NULL,        -- encoded bytes
  CHECK (base_step IS NULL OR base_step < step)  -- a delta refers to an earlier checkpoint
);

-- Optional answers to a questionnaire (face-validity studies), attached after the session.
CREATE TABLE questionnaire (
  participant TEXT NOT NULL,     -- who answered (usually meta.participant)
  item        TEXT NOT NULL,     -- questionnaire item id
  scale       INTEGER NOT NULL CHECK (scale IN (5, 7)),  -- Likert scale points
  answer      INTEGER CHECK (answer IS NULL OR answer BETWEEN 1 AND scale),  -- NULL = free text only
  free_text   TEXT NOT NULL DEFAULT '',  -- optional comment
  PRIMARY KEY (participant, item)
);
