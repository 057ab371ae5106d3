-- frames: the columns the engine's per-chunk pass reads, one row per frame, in the order the
-- metrics need (episode by episode, frame_index ascending). Landed files are nearly always in that
-- order already, so the engine asks without ORDER BY first and only sorts when it finds otherwise.
SELECT episode_index, frame_index, timestamp{% if action %}, action{% endif %}{% if state %}, state{% endif %}{% for c in extra %}, {{ c | ident }}{% endfor %}
FROM steps
{% if filtered %}WHERE episode_index IN (SELECT unnest($episodes)){% endif %}
{% if ordered %}ORDER BY episode_index, frame_index{% endif %}
