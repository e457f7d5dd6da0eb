//! One file per subcommand group; each turns raw flags into validated settings
//! and calls the library.

pub mod bench;
pub mod check;
pub mod converge;
pub mod cycles;
pub mod estimate;
pub mod flags;
pub mod maps;
pub mod merge;
pub mod optimize;
pub mod paper;
pub mod progress;
pub mod scenario;
pub mod settings;
pub mod simulate;
pub mod space;
pub mod sweep;
pub mod tum;
