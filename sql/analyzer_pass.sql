-- One pass over one view computing several metrics per episode (used by the materialiser). Over
-- a per-frame view the macros aggregate; over a per-episode view they are scalar, and the pass
-- runs a range of episodes at a time (the BETWEEN reaches the Parquet scan, so memory stays
-- bounded by the range's frames).
SELECT episode_index{% for m in metrics %},
    {{ m.call }} AS {{ m.name | ident }}{% endfor %}
FROM {{ view }}
WHERE true
{% if ranged %}  AND episode_index BETWEEN $first AND $last{% endif %}
{% if filtered %}  AND episode_index IN (SELECT unnest($episodes)){% endif %}
{% if grouped %}GROUP BY episode_index{% endif %}
