"""The engine: workspace, catalog (DuckDB views and macros), and materialisation of metrics."""
