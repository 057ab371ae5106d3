"""Scheduled audits: a project file of datasets and checks (calibra.yml), `calibra run` keeping
every result as append-only history tables, and `calibra history` reading the trend back."""
