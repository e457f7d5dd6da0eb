//! Load cycles (MODEL.md §5): recorded-signal format, importer, preprocessing
//! into a distance-grid demand, and the reference-operation synthesizer.

pub mod demand;

pub use demand::{Demand, DemandPoint};
