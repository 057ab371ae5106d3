-- steps: one row per frame in canonical columns (DESIGN.md). It reads the landed Parquet in place,
-- and DuckDB reads only the columns a query names, so image columns are never touched.
CREATE OR REPLACE VIEW steps AS
{% include "steps_scan.sql" %};
