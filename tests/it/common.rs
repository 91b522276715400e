//! Shared fixtures: the workspace's test arms live in `flexarm_model::fixtures` (the dynamics crate's
//! own tests use them too).

pub(crate) use flexarm_model::fixtures::*;
