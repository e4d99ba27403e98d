//! Integration tests, one binary: see `suite/` for the modules.

mod suite;
