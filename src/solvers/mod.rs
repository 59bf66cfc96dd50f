//! Linear solvers: the pressure equation ([`poisson`]) and the momentum predictor
//! ([`stencil`]).

pub mod poisson;
pub mod stencil;
