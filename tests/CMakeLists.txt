# tests and benchmarks that span folders
