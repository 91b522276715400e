//! Empty library: the tests live in `it/`. It carries the README's code example as a doc-test, so
//! that the example compiles against the current API.

#[cfg(doctest)]
#[doc = include_str!("../../README.md")]
pub struct ReadmeDoctest;
