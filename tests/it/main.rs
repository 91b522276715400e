//! flexarm's integration tests: one binary, a module per layer and per paper figure/table.
#![allow(non_snake_case, missing_docs, clippy::print_stdout)]

mod aba;
mod alloc;
mod beam;
mod common;
mod control;
mod estimation;
mod frequency;
mod fu_adaptive;
mod fu_joint;
mod fuzz;
mod metrics;
mod model;
mod observer;
mod opcount;
mod packaging;
mod perturbation;
mod python;
mod registry;
mod resolved;
mod robust;
mod sim;
mod spillover;
mod step_check;
mod sweep;
mod tidy;
mod timescale;
