//! The GPU backend (docs/model.md §1, §6): the lane loop of `src/model/lane.rs` as the
//! WGSL kernel `shaders/lane.wgsl`, one invocation per lane, f32 throughout.
//!
//! - `context`: adapter choice (`--backend auto|gpu|cpu`, `--adapter NAME`), the
//!   device, the pipeline and the buffers, built once and reused for every batch.
//! - `layout`: the `#[repr(C)]` parameter blocks shared with WGSL, each with
//!   its field table (tests/shaders.rs compares them with the WGSL structs).
//! - `state`: the lane-state field table, the source of
//!   `shaders/generated/state.wgsl` and of the read-back offsets.
//! - [`GpuError`] (one variant per cause) and [`falls_back`] (the policy of
//!   `--backend auto`) are defined in `crate::error::gpu` and re-exported here.
//! - `dispatch`: lanes in batches, each batch in dispatches of a bounded number of
//!   steps until a done-counter says every lane of the batch has finished.

pub mod context;
pub mod dispatch;
pub mod layout;
pub mod state;

pub use crate::error::gpu::{falls_back, GpuError, GpuResult};
pub use context::{AdapterSummary, BackendChoice, GpuContext};
pub use dispatch::GpuFailure;

use serde::{Deserialize, Serialize};

/// The lane kernel, embedded so the binary runs from anywhere: lane.wgsl, the
/// hybrid components and the generated lane-state accessors.
pub const LANE_WGSL: &str = concat!(
    include_str!("../../shaders/lane.wgsl"),
    "\n",
    include_str!("../../shaders/hybrid.wgsl"),
    "\n",
    include_str!("../../shaders/generated/state.wgsl")
);
/// Test entry points for the per-function WGSL-versus-Rust tests; compiled
/// appended to [`LANE_WGSL`] so the tests run the kernel's own function text.
pub const TEST_FUNCTIONS_WGSL: &str = include_str!("../../shaders/test_functions.wgsl");

/// The `[gpu]` section of the config: how lanes are cut into dispatches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct GpuParams {
    /// Time steps each lane advances per dispatch (bounded so no driver
    /// watchdog kills a long dispatch; 2000 steps = 2 s simulated at 1 ms).
    pub steps_per_dispatch: u32,
    /// Invocations per workgroup.
    pub workgroup_size: u32,
    /// Most lanes in one batch (0: as many as the device limits allow).
    pub max_batch_lanes: u32,
    /// Dispatches submitted between two reads of the done-counter.
    pub dispatches_per_check: u32,
}

impl Default for GpuParams {
    fn default() -> Self {
        Self {
            steps_per_dispatch: 4000,
            workgroup_size: 64,
            max_batch_lanes: 0,
            dispatches_per_check: 1,
        }
    }
}

impl GpuParams {
    /// Refuses values the kernel cannot run with, naming the field.
    pub fn validate(&self) -> crate::Result<()> {
        let fail = |field: &str, value: u32, reason: &str| crate::Error::Config {
            source_name: "config".into(),
            field: format!("gpu.{field}"),
            value: value.to_string(),
            reason: reason.into(),
        };
        // The ranges documented in src/default.toml; llvmpipe stops a shader
        // loop after 65,535 iterations; batches hold at most 2^20 lanes.
        for (field, value, lo, hi) in [
            ("steps_per_dispatch", self.steps_per_dispatch, 1, 65_000),
            ("workgroup_size", self.workgroup_size, 1, 1024),
            ("max_batch_lanes", self.max_batch_lanes, 0, 1 << 20),
            ("dispatches_per_check", self.dispatches_per_check, 1, 1000),
        ] {
            if !(lo..=hi).contains(&value) {
                return Err(fail(field, value, &format!("must be in [{lo}, {hi}]")));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpu_params_refuse_zero_steps_and_oversized_workgroups() {
        assert!(GpuParams::default().validate().is_ok());
        let e = GpuParams {
            steps_per_dispatch: 0,
            ..GpuParams::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("gpu.steps_per_dispatch"), "{e}");
        let e = GpuParams {
            workgroup_size: 2048,
            ..GpuParams::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("2048"), "{e}");
    }

    #[test]
    fn gpu_params_read_from_toml_with_defaults() {
        let p: GpuParams = toml::from_str("steps_per_dispatch = 1000").unwrap();
        assert_eq!(p.steps_per_dispatch, 1000);
        assert_eq!(p.workgroup_size, 64);
        assert!(toml::from_str::<GpuParams>("steps = 1").is_err());
    }
}
