"""calibra serve: the workspace's datasets over a REST API (FastAPI) and a dashboard (the serve extra)."""
