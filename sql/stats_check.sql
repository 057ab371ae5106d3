-- stats_check: where meta/stats.json's declared per-dimension range of action or state disagrees
-- with the data (beyond 0.1% of the dimension's range): stale statistics normalise a policy wrong.
CREATE OR REPLACE VIEW stats_check AS
WITH declared AS (
    SELECT * FROM (VALUES {% for role, stats in declared_stats.items() %}{% for i in range(stats['min'] | length) %}
        ({{ role | literal }}, {{ i + 1 }}, {{ stats['min'][i] }}::DOUBLE, {{ stats['max'][i] }}::DOUBLE),{% endfor %}{% endfor %}
        (NULL, NULL, NULL::DOUBLE, NULL::DOUBLE)) v(role, dim, declared_low, declared_high)
    WHERE role IS NOT NULL
),
measured AS (
    SELECT 'action' AS role, unnest(range(1, len(action_low) + 1)) AS dim,
           unnest(action_low) AS low, unnest(action_high) AS high FROM dataset_constants
    UNION ALL
    SELECT 'state', unnest(range(1, len(state_low) + 1)), unnest(state_low), unnest(state_high)
    FROM dataset_constants
)
SELECT d.role, d.dim, d.declared_low, m.low, d.declared_high, m.high
FROM declared d LEFT JOIN measured m USING (role, dim)
WHERE m.low IS NULL
   OR abs(d.declared_low - m.low) > 0.001 * greatest(m.high - m.low, 1e-9)
   OR abs(d.declared_high - m.high) > 0.001 * greatest(m.high - m.low, 1e-9);
