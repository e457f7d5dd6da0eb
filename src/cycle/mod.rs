//! Load cycles (docs/model.md §5): recorded-signal format, importer, preprocessing
//! into a distance-grid demand, and the reference-operation synthesizer.
//!
//! recording (CSV + TOML sidecar, checked against the plausibility limits)
//! → preprocess (engine, traction and PTO power, draft, gradient; the limits
//! on the loads) → Demand on a uniform distance grid → a mix of demands
//! (`validate_mix`); `can` decodes CAN logs (J1939) into the recording format.

pub mod can;
pub mod demand;
pub mod gaps;
pub mod limits;
pub mod preprocess;
pub mod recording;
pub mod reference;
pub mod stats;
pub mod synth;
pub mod tum;

pub use demand::{scale_demand, validate_mix, validate_time_shares, Demand, DemandPoint};
pub use limits::{Limits, LIMITS};
pub use preprocess::{preprocess, PreprocessParams};
pub use recording::{load, load_from_bytes, load_from_str, CycleMeta, Recording, Sample};
pub use reference::{reference_demands, reference_recordings};
pub use synth::{synthesize, Operation, Synthesized};
