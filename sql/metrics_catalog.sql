-- metrics_catalog: one row per loaded macro: name, version, analyzer, unit, better, description.
CREATE OR REPLACE TABLE metrics_catalog AS
SELECT * FROM macro_rows;
