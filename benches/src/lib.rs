//! Benchmarks of flexid (see BENCHMARKS.md).
