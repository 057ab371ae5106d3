-- frames: the columns the engine's per-chunk pass reads, one row per frame, in the order the
-- metrics need (episode by episode, frame_index ascending). Landed files are nearly always in that
-- order already, so the engine asks without ORDER BY first and only sorts when it finds otherwise.
SELECT episode_index, frame_index, timestamp{% if action %}, action{% endif %}{% if state %}, state{% endif %}{% for c in extra %}, {{ c | ident }}{% endfor %}
-- Given a group of files (scan: the steps view's context with some of its files), only those:
-- DuckDB holds per-file state for every file of a scan until it ends (100 MB over 20,000 files).
FROM {% if scan %}({% include "steps_scan.sql" %}){% else %}steps{% endif %}
{% if filtered %}WHERE episode_index IN (SELECT unnest($episodes)){% endif %}
{% if ordered %}ORDER BY episode_index, frame_index{% endif %}
