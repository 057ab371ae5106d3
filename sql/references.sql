-- reference_profiles: the reference profiles (shipped, and the user's at $CALIBRA_HOME/references
-- when the catalog was built), one row each; reference_metrics: their per-metric mean, interval
-- and spread. "references", the old name, stays for SQL that quotes it (unquoted it is a keyword).
-- The profiles' columns are named, not detected: detecting them read every profile whole each time
-- a catalog was built (35 ms of a small dataset's 0.5 s); a profile without one reads NULL there.
CREATE OR REPLACE VIEW reference_profiles AS
SELECT name, description, source, format, format_version, robot, control_mode, fps, action_dim, state_dim,
       n_episodes, n_frames, created, calibra_version, filename AS path
FROM read_json({{ reference_files | sql_list }}, filename = true,
               columns = {name: 'VARCHAR', description: 'VARCHAR', source: 'VARCHAR', format: 'VARCHAR',
                          format_version: 'VARCHAR', robot: 'VARCHAR', control_mode: 'VARCHAR', fps: 'DOUBLE',
                          action_dim: 'BIGINT', state_dim: 'BIGINT', n_episodes: 'BIGINT', n_frames: 'BIGINT',
                          created: 'DATE', calibra_version: 'VARCHAR'});

CREATE OR REPLACE VIEW "references" AS SELECT * FROM reference_profiles;

CREATE OR REPLACE VIEW reference_metrics AS
SELECT r.name AS reference, m.key AS metric,
       (m.value ->> 'mean')::DOUBLE AS mean, (m.value ->> 'ci_low')::DOUBLE AS ci_low,
       (m.value ->> 'ci_high')::DOUBLE AS ci_high, (m.value ->> 'p10')::DOUBLE AS p10,
       (m.value ->> 'p50')::DOUBLE AS p50, (m.value ->> 'p90')::DOUBLE AS p90,
       (m.value ->> 'n_episodes')::BIGINT AS n_episodes
FROM read_json({{ reference_files | sql_list }}, columns = {name: 'VARCHAR', metrics: 'JSON'}) r,
     json_each(r.metrics) m;
