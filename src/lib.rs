//! `ddpm`: gas–solid flow simulation with the improved dense discrete phase model
//! (DDPM) and the two-fluid model (TFM) as its control. See README.md and
//! ARCHITECTURE.md for the layers; each module documents the equations it discretises.

// Index loops are the natural form of the stencil kernels; the limiters are not clamps.
#![allow(clippy::needless_range_loop, clippy::manual_clamp)]

pub mod boundary;
pub mod cli;
pub mod closures;
pub mod fields;
pub mod grid;
pub mod io;
pub mod models;
pub mod operators;
pub mod parcels;
pub mod platform;
pub mod simulation;
pub mod solvers;
