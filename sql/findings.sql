-- findings: what landing saw disagree with the dataset's own description (unreadable files,
-- stray files, totals and lengths that disagree with meta/).
CREATE OR REPLACE VIEW findings AS
SELECT *
FROM read_parquet({{ folder | path_literal('findings.parquet') }});
