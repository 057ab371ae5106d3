"""Reports: each one a query over the catalog's views, returning plain data the CLI renders."""
