//! Efficiency maps (MODEL.md §4): format, loader, generators, validation, plots.

pub mod grid;

pub use grid::{EffMap, Grid, Lookup, MachineType, MapMeta, Scaled};
