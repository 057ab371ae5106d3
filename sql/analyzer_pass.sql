-- One pass over one per-frame view computing several metrics per episode (used by the
-- materialiser): every SQL macro reading that view aggregates over the same scan.
SELECT episode_index{% for m in metrics %},
    {{ m.call }} AS {{ m.name | ident }}{% endfor %}
FROM {{ view }}
{% if filtered %}WHERE episode_index IN (SELECT unnest($episodes)){% endif %}
GROUP BY episode_index
