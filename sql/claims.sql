-- claims: the claim registry (claims/*.json), one row per claim, with its confidence derived from
-- the supporting evidence exactly as `calibra claims` derives it (thresholds from calibra.reports.claims).
CREATE OR REPLACE VIEW claims AS
SELECT id, status, assertion, metric, statistic, falsification,
       len(list_filter(evidence, lambda e: e.supports)) AS supporting,
       len(list_filter(evidence, lambda e: NOT e.supports)) AS contradicting,
       CASE {% for low, label in confidence %}WHEN len(list_filter(evidence, lambda e: e.supports)) >= {{ low }} THEN {{ label | literal }} {% endfor %}END AS confidence,
       evidence
FROM read_json({{ claim_files | sql_list }}, union_by_name = true);
