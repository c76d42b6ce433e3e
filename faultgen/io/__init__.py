"""Storage: the one row schema and the one Parquet reader/writer."""
