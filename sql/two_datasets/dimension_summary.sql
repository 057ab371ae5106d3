-- One side's action or state, per dimension: frames, range, mean, standard deviation and the
-- quantile function at $probs. W1 and KS are computed from these; no frame leaves DuckDB.
WITH v AS (
    SELECT unnest(generate_series(1, len({{ role }}))) AS d, unnest({{ role }})::DOUBLE AS x
    FROM {{ side }}.steps
    WHERE {{ role }} IS NOT NULL
)
SELECT d, count(*) AS n, min(x) AS lo, max(x) AS hi, avg(x) AS mean, coalesce(stddev_samp(x), 0) AS std,
       quantile_disc(x, $probs) AS q  -- exact, and three times faster than quantile_cont here
FROM v
WHERE isfinite(x)
GROUP BY d
ORDER BY d;
