-- One side's action or state, per dimension, counted in $bins equal bins over edges both sides
-- share ($lows, $highs per dimension, 1-based $dims): what KL and coverage are computed from.
WITH v AS (
    SELECT unnest(generate_series(1, len({{ role }}))) AS d, unnest({{ role }})::DOUBLE AS x
    FROM {{ side }}.steps
    WHERE {{ role }} IS NOT NULL
),
edges AS (
    SELECT unnest($dims) AS d, unnest($lows) AS lo, unnest($highs) AS hi
)
SELECT v.d,
       least(greatest(floor((x - e.lo) / nullif(e.hi - e.lo, 0) * $bins), 0), $bins - 1)::INT AS bin,
       count(*) AS n
FROM v JOIN edges e USING (d)
WHERE isfinite(x)
GROUP BY ALL
ORDER BY 1, 2;
