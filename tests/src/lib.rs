//! Integration and snapshot tests for flexid live in tests/tests.
