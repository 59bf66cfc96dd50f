//! Input and output: case files, model setup from a case, output folders and files
//! written atomically.

pub mod case;
pub mod checkpoint;
pub mod compare;
pub mod memory;
pub mod output;
pub mod plot;
pub mod report;
pub mod setup;
pub mod vtk;
pub mod writers;
