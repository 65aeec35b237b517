-- roboqc quality database, schema 1. The same text runs on SQLite and PostgreSQL: only types
-- both engines share (TEXT, BIGINT, DOUBLE PRECISION), text keys instead of auto-increment ids,
-- and times as RFC 3339 UTC text (which sorts chronologically).

-- One `roboqc check` or `roboqc watch` invocation.
CREATE TABLE runs (
    run_id TEXT PRIMARY KEY,
    command TEXT NOT NULL,              -- check | watch
    status TEXT NOT NULL,               -- running | complete | stopped
    started_at TEXT NOT NULL,
    finished_at TEXT,
    roboqc_version TEXT NOT NULL,
    spec_hash TEXT NOT NULL,
    checks TEXT NOT NULL,               -- the enabled check codes, comma-separated
    dataset_path TEXT NOT NULL,
    dataset_format TEXT NOT NULL,
    host TEXT NOT NULL,
    episodes_written BIGINT NOT NULL DEFAULT 0
);
CREATE INDEX runs_started ON runs (started_at);

-- One episode checked with one spec, one check set and one roboqc version, on one version of
-- its files. `result_id` hashes exactly that identity, so checking it again updates this row
-- (times_checked, last_*) instead of adding one; a changed file or spec is a new row, and the
-- old one stays as history.
CREATE TABLE results (
    result_id TEXT PRIMARY KEY,
    dataset_path TEXT NOT NULL,
    dataset_format TEXT NOT NULL,
    episode_index BIGINT NOT NULL,
    episode_id TEXT NOT NULL,
    source TEXT NOT NULL,
    content_hash TEXT NOT NULL,
    spec_hash TEXT NOT NULL,
    checks TEXT NOT NULL,
    roboqc_version TEXT NOT NULL,
    verdict TEXT NOT NULL,              -- pass | warn | fail
    score DOUBLE PRECISION,
    task TEXT,
    operator TEXT,
    session TEXT,
    success BIGINT,                     -- 1 / 0 / NULL when the dataset has no label
    fail_count BIGINT NOT NULL,
    warn_count BIGINT NOT NULL,
    info_count BIGINT NOT NULL,
    first_run_id TEXT NOT NULL,
    last_run_id TEXT NOT NULL,
    first_checked_at TEXT NOT NULL,
    last_checked_at TEXT NOT NULL,
    times_checked BIGINT NOT NULL,
    report_json TEXT NOT NULL           -- the episode's entry of the JSON report
);
CREATE INDEX results_episode ON results (dataset_path, episode_id, last_checked_at);
CREATE INDEX results_checked ON results (last_checked_at);

CREATE TABLE findings (
    result_id TEXT NOT NULL REFERENCES results (result_id) ON DELETE CASCADE,
    seq BIGINT NOT NULL,
    code TEXT NOT NULL,
    check_name TEXT NOT NULL,
    severity TEXT NOT NULL,
    stream TEXT,
    value DOUBLE PRECISION,
    threshold DOUBLE PRECISION,
    unit TEXT,
    start_secs DOUBLE PRECISION,
    end_secs DOUBLE PRECISION,
    message TEXT NOT NULL,
    hint TEXT NOT NULL,
    PRIMARY KEY (result_id, seq)
);
CREATE INDEX findings_code ON findings (code);

CREATE TABLE metrics (
    result_id TEXT NOT NULL REFERENCES results (result_id) ON DELETE CASCADE,
    name TEXT NOT NULL,
    value DOUBLE PRECISION NOT NULL,
    PRIMARY KEY (result_id, name)
);

-- Which results each run wrote (a result checked by three runs has three rows here).
CREATE TABLE run_results (
    run_id TEXT NOT NULL REFERENCES runs (run_id),
    result_id TEXT NOT NULL REFERENCES results (result_id) ON DELETE CASCADE,
    written_at TEXT NOT NULL,
    latency_secs DOUBLE PRECISION,      -- watch: episode complete → result committed
    PRIMARY KEY (run_id, result_id)
);
