-- episode_verdicts: certify's rules (certify_rules, registered from certify_rules.csv) applied to
-- each episode of $episodes as if it were a dataset of one — the mean, 90th percentile and max of a
-- metric over one episode are its value; a dataset fraction is 1 where the episode is one of them —
-- plus the live checks an operator needs while recording, which certify reads at the dataset level:
-- the episode's own rate against the declared fps (5%, as flags' fps_mismatch) and its timestamps
-- against the frame_index / fps grid (LeRobot's tolerance_s, $tolerance_s).
WITH long AS (
    UNPIVOT (
        SELECT episode_index{% for m in metric_columns %}, {{ m | ident }}::DOUBLE AS {{ m | ident }}{% endfor %},
               (n_frames < $chunk)::INT::DOUBLE AS short_for_policy_fraction
        FROM episode_metrics
        WHERE list_contains($episodes, episode_index)
    ) ON COLUMNS(* EXCLUDE (episode_index)) INTO NAME metric VALUE value
),
measured AS (
    SELECT l.episode_index, l.metric, s.statistic, l.value
    FROM long l, (VALUES ('mean'), ('p90'), ('max')) s(statistic)
    WHERE l.metric <> 'short_for_policy_fraction'
    UNION ALL
    SELECT episode_index, metric, 'dataset', value FROM long WHERE metric = 'short_for_policy_fraction'
    UNION ALL
    SELECT e.episode_index, 'near_duplicate_fraction', 'dataset',
           (e.episode_index IN (SELECT episode_b FROM near_duplicates))::INT::DOUBLE
    FROM episodes e WHERE list_contains($episodes, e.episode_index)
    UNION ALL
    SELECT e.episode_index, 'failed_demo_fraction', 'dataset', (e.success IS NOT NULL AND NOT e.success)::INT::DOUBLE
    FROM episodes e WHERE list_contains($episodes, e.episode_index)
    UNION ALL
    SELECT m.episode_index, 'short_episode_fraction', 'dataset',
           (m.n_frames < 0.5 * (SELECT median(n_frames) FROM episode_metrics))::INT::DOUBLE
    FROM episode_metrics m WHERE list_contains($episodes, m.episode_index)
),
judged AS (
    SELECT m.episode_index, r.rule, r.metric, r.direction, r.warn, r.fail, r.remediation, m.value,
           CASE
               WHEN m.value IS NULL OR NOT isfinite(m.value) THEN 'unmeasured'
               -- One near-duplicate, failed or short episode is what a dataset's fraction counts,
               -- not a broken recording: it warns, whatever the fraction's failure threshold.
               WHEN r.statistic = 'dataset' AND m.value > 0 THEN 'warn'
               WHEN r.direction = 'above' AND m.value > r.fail THEN 'fail'
               WHEN r.direction = 'below' AND m.value < r.fail THEN 'fail'
               WHEN r.direction = 'above' AND m.value > r.warn THEN 'warn'
               WHEN r.direction = 'below' AND m.value < r.warn THEN 'warn'
               ELSE 'pass'
           END AS outcome
    FROM certify_rules r
    JOIN measured m USING (metric, statistic)
    WHERE r.control_mode IN ('any', $control_mode) AND r.policy IN ('any', $policy)
),
rules AS (
    SELECT episode_index, rule AS "check", metric, value, outcome,
           CASE WHEN outcome = 'fail' THEN fail ELSE warn END AS threshold,
           replace(remediation, '{episodes}', episode_index::VARCHAR) AS remediation,
           printf('%s = %.4g (%s %s %g)', metric, value, CASE WHEN outcome = 'fail' THEN 'fails' ELSE 'warns' END,
                  direction, CASE WHEN outcome = 'fail' THEN fail ELSE warn END) AS message
    FROM judged
),
live AS (
    SELECT episode_index, 'rate' AS "check", 'median_dt_s' AS metric, 1 / median_dt_s AS value,
           CASE WHEN abs(1 / (median_dt_s * $fps) - 1) > 0.05 THEN 'warn' ELSE 'pass' END AS outcome,
           $fps AS threshold,
           'Check the recorder''s load and the camera''s rate: frames arrive slower or faster than the declared fps'
               AS remediation,
           printf('effective rate %.3g Hz against the declared %g fps', 1 / median_dt_s, $fps) AS message
    FROM episode_metrics
    WHERE list_contains($episodes, episode_index) AND median_dt_s > 0 AND $fps > 0
    UNION ALL
    SELECT episode_index, 'tolerance_s', 'grid_offset_s', grid_offset_s,
           CASE WHEN grid_offset_s > $tolerance_s THEN 'warn' ELSE 'pass' END, $tolerance_s,
           'Re-stamp or resample the episode: LeRobot refuses timestamps off the frame_index / fps grid by more '
               || 'than tolerance_s',
           printf('timestamps stray %.3g s from the frame_index / fps grid (tolerance_s %g)', grid_offset_s,
                  $tolerance_s)
    FROM episode_metrics
    WHERE list_contains($episodes, episode_index) AND grid_offset_s IS NOT NULL
)
SELECT episode_index, "check", metric, value, outcome, threshold, remediation, message FROM rules
UNION ALL
SELECT * FROM live
ORDER BY episode_index, CASE outcome WHEN 'fail' THEN 0 WHEN 'warn' THEN 1 ELSE 2 END, "check";
