-- stats_check: where meta/stats.json's declared per-dimension statistics of action or state
-- disagree with the data — min or max beyond 0.1% of the dimension's range, mean or std beyond 1%
-- of its std: stale statistics normalise a policy wrong.
CREATE OR REPLACE VIEW stats_check AS
WITH declared AS (
    SELECT * FROM (VALUES {% for role, stats in declared_stats.items() %}{% for i in range(stats['min'] | length) %}
        ({{ role | literal }}, {{ i + 1 }}, {{ stats['min'][i] | number }}::DOUBLE, {{ stats['max'][i] | number }}::DOUBLE,
         {{ stats['mean'][i] | number }}::DOUBLE, {{ stats['std'][i] | number }}::DOUBLE),{% endfor %}{% endfor %}
        (NULL, NULL, NULL::DOUBLE, NULL::DOUBLE, NULL::DOUBLE, NULL::DOUBLE))
        v(role, dim, declared_low, declared_high, declared_mean, declared_std)
    WHERE role IS NOT NULL
),
measured AS (
    SELECT 'action' AS role, unnest(range(1, len(action_low) + 1)) AS dim, unnest(action_low) AS low,
           unnest(action_high) AS high, unnest(action_mean) AS mean, unnest(action_std) AS std
    FROM dataset_constants
    UNION ALL
    SELECT 'state', unnest(range(1, len(state_low) + 1)), unnest(state_low), unnest(state_high),
           unnest(state_mean), unnest(state_std)
    FROM dataset_constants
),
compared AS (
    SELECT d.*, m.low, m.high, m.mean, m.std,
           -- float32 data summed in float64 and float32 statistics differ by ~1e-6 relative
           1e-5 * greatest(abs(m.mean), m.high - m.low, 1e-9) AS floor
    FROM declared d LEFT JOIN measured m USING (role, dim)
)
SELECT role, dim,
       CASE WHEN low IS NULL THEN 'dimension'
            WHEN abs(declared_low - low) > 0.001 * (high - low) + floor THEN 'min'
            WHEN abs(declared_high - high) > 0.001 * (high - low) + floor THEN 'max'
            WHEN abs(declared_mean - mean) > 0.01 * std + floor THEN 'mean'
            ELSE 'std' END AS statistic,
       CASE statistic WHEN 'min' THEN declared_low WHEN 'max' THEN declared_high
                      WHEN 'mean' THEN declared_mean WHEN 'std' THEN declared_std END AS declared,
       CASE statistic WHEN 'min' THEN low WHEN 'max' THEN high
                      WHEN 'mean' THEN mean WHEN 'std' THEN std END AS measured
FROM compared
WHERE low IS NULL
   OR abs(declared_low - low) > 0.001 * (high - low) + floor
   OR abs(declared_high - high) > 0.001 * (high - low) + floor
   OR abs(declared_mean - mean) > 0.01 * std + floor
   OR abs(declared_std - std) > 0.01 * std + floor;
