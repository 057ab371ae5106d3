-- One pass over one view computing several metrics per episode (used by the materialiser).
SELECT episode_index{% for m in metrics %},
    {{ m.call }} AS {{ m.name | ident }}{% endfor %}
FROM {{ view }}
{% if filtered %}WHERE episode_index IN (SELECT unnest($episodes)){% endif %}
GROUP BY episode_index
