//! Empty library: the tests live in `it/`.
