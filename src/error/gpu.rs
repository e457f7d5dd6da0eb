//! Why the GPU backend could not run, one cause per variant, and whether
//! `--backend auto` may give the work to the CPU instead ([`falls_back`]).

/// A GPU failure. Each message is one sentence naming the adapter, map or
/// limit and the value; the crate's `Error::Gpu` prints it once after "GPU: ".
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GpuError {
    /// The backends searched offer no adapter at all.
    #[error(
        "no adapter found ({searched}); a GPU driver, or Mesa's lavapipe \
         (mesa-vulkan-drivers) or llvmpipe (WGPU_BACKEND=gl), provides one"
    )]
    NoAdapter { searched: String },
    /// `--adapter NAME` matches none of the adapters found.
    #[error(
        "no adapter name contains '{name}' (adapters: {}; {searched})",
        list(adapters)
    )]
    AdapterNotFound {
        name: String,
        adapters: Vec<String>,
        searched: String,
    },
    /// Adapters were found, and each failed for the reason given.
    #[error("no adapter can run the kernel ({searched}): {}", join(tried))]
    NoUsableAdapter {
        searched: String,
        tried: Vec<GpuError>,
    },
    #[error("{adapter}: {limit} is {offered}, {needed_by} needs {needed}")]
    MissingLimit {
        adapter: String,
        limit: String,
        needed: u64,
        offered: u64,
        /// What needs it: "the kernel", "the psm map grid 301×101".
        needed_by: String,
    },
    #[error("{adapter}: no {feature} support, which the kernel needs")]
    MissingFeature { adapter: String, feature: String },
    /// The adapter would not give a device.
    #[error("{adapter}: request_device: {reason}")]
    DeviceRequest { adapter: String, reason: String },
    #[error("{adapter}: device lost while {doing}: {reason}")]
    DeviceLost {
        adapter: String,
        doing: String,
        reason: String,
    },
    /// wgpu refused a shader, pipeline, bind group or buffer operation.
    #[error("{adapter}: validation error while {doing}: {text}")]
    Validation {
        adapter: String,
        doing: String,
        text: String,
    },
    /// The driver failed on something wgpu accepted (e.g. its shader compiler).
    #[error("{adapter}: internal error while {doing}: {text}")]
    Internal {
        adapter: String,
        doing: String,
        text: String,
    },
    #[error("{adapter}: out of memory while {doing}: {text}")]
    OutOfMemory {
        adapter: String,
        doing: String,
        text: String,
    },
    #[error("{adapter}: {what} take {bytes} bytes, over {limit} {max}")]
    BufferTooLarge {
        adapter: String,
        what: String,
        bytes: u64,
        limit: String,
        max: u64,
    },
    /// The done-counter stopped short of the batch's lanes after more
    /// dispatches than its longest lane needs.
    #[error(
        "{adapter}: {remaining} of {lanes} lanes still running after {dispatches} dispatches \
         of {steps} steps (the longest lane may take {longest} steps); software adapters have \
         been seen to cut long dispatches short: try a smaller --steps-per-dispatch (e.g. 500)"
    )]
    Stalled {
        adapter: String,
        remaining: u32,
        lanes: u32,
        dispatches: u64,
        steps: u32,
        longest: u32,
    },
    /// A map the maps texture cannot hold as the kernel reads it.
    #[error("{map} map: {reason}")]
    MapGrid { map: String, reason: String },
    /// Lanes or cycles that break the kernel's contract (a caller's bug).
    #[error("the job cannot run on the kernel: {reason}")]
    Job { reason: String },
    /// A device call that failed without saying why (mapping, polling).
    #[error("{adapter}: {doing}: {reason}")]
    Other {
        adapter: String,
        doing: String,
        reason: String,
    },
}

pub type GpuResult<T> = std::result::Result<T, GpuError>;

fn list(names: &[String]) -> String {
    if names.is_empty() {
        "none found".to_string()
    } else {
        names.join(" | ")
    }
}

fn join(errors: &[GpuError]) -> String {
    let all: Vec<String> = errors.iter().map(ToString::to_string).collect();
    all.join("; ")
}

/// Whether `--backend auto` gives the work to the CPU (with a note naming
/// the cause) rather than failing. `--backend gpu` never falls back.
///
/// Falls back where the GPU cannot do what the CPU can, through no fault of
/// the job: no adapter, no adapter of the `--adapter` name (a name cannot be
/// checked without the hardware: a script may name a card some nodes lack),
/// a missing limit or feature, a device that will not start, is lost, runs
/// out of memory, fails inside its driver or stalls mid-run (lanes already
/// finished are kept; the rest run on the CPU), a buffer over the device's
/// limits, and device calls that fail without a reason.
///
/// Refuses on a validation error, a map grid the texture cannot hold and a
/// job that breaks the kernel's contract: the limits the kernel needs are
/// checked before it is built, so what wgpu still refuses, and maps or lanes
/// the loader and `prepare` should have made right, are bugs or bad input,
/// which a silent CPU run would hide. `NoUsableAdapter` falls back only if
/// every adapter's cause does: a kernel that fails validation on one adapter
/// is a bug whatever the others lack. The CI's software adapters build the
/// kernel (tests/gpu.rs fails under CI=true otherwise), so refusing there
/// breaks no run that worked.
pub fn falls_back(e: &GpuError) -> bool {
    use GpuError::*;
    match e {
        NoAdapter { .. }
        | AdapterNotFound { .. }
        | MissingLimit { .. }
        | MissingFeature { .. }
        | DeviceRequest { .. }
        | DeviceLost { .. }
        | Internal { .. }
        | OutOfMemory { .. }
        | BufferTooLarge { .. }
        | Stalled { .. }
        | Other { .. } => true,
        NoUsableAdapter { tried, .. } => tried.iter().all(falls_back),
        Validation { .. } | MapGrid { .. } | Job { .. } => false,
    }
}

impl From<GpuError> for crate::Error {
    fn from(e: GpuError) -> Self {
        crate::Error::Gpu(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: &str = "llvmpipe (LLVM 15.0.7, 256 bits)";

    fn s(v: &str) -> String {
        v.to_string()
    }

    type Case = (GpuError, Vec<&'static str>, bool);

    fn validation() -> GpuError {
        GpuError::Validation {
            adapter: s(A),
            doing: s("building the kernel"),
            text: s("Shader 'lane.wgsl' parsing error"),
        }
    }

    /// One of each cause, with the values its message must name and whether
    /// `auto` falls back on it.
    fn each() -> Vec<Case> {
        let mut all = adapter_causes();
        all.extend(run_causes());
        all.extend(limit_and_input_causes());
        all
    }

    /// The causes of finding no adapter that can run the kernel.
    fn adapter_causes() -> Vec<Case> {
        use GpuError::*;
        let validation = validation();
        let limit = MissingLimit {
            adapter: s(A),
            limit: s("max_storage_buffers_per_shader_stage"),
            needed: 8,
            offered: 4,
            needed_by: s("the kernel"),
        };
        vec![
            (
                NoAdapter {
                    searched: s("searched vulkan, gl (WGPU_BACKEND unset)"),
                },
                vec!["no adapter found", "searched vulkan, gl", "lavapipe"],
                true,
            ),
            (
                AdapterNotFound {
                    name: s("NoSuchCard"),
                    adapters: vec![s(A), s("NVIDIA H100")],
                    searched: s("searched vulkan (WGPU_BACKEND unset)"),
                },
                vec!["'NoSuchCard'", A, "NVIDIA H100", "searched vulkan"],
                true,
            ),
            (
                NoUsableAdapter {
                    searched: s("searched vulkan"),
                    tried: vec![limit.clone()],
                },
                vec!["no adapter can run the kernel", "is 4", "needs 8"],
                true,
            ),
            (
                NoUsableAdapter {
                    searched: s("searched vulkan"),
                    tried: vec![limit.clone(), validation.clone()],
                },
                vec!["is 4", "parsing error"],
                false,
            ),
            (
                limit,
                vec![A, "max_storage_buffers_per_shader_stage is 4", "needs 8"],
                true,
            ),
            (
                MissingFeature {
                    adapter: s(A),
                    feature: s("compute shader"),
                },
                vec![A, "compute shader"],
                true,
            ),
            (
                DeviceRequest {
                    adapter: s(A),
                    reason: s("limits exceeded"),
                },
                vec![A, "request_device", "limits exceeded"],
                true,
            ),
        ]
    }

    /// The causes of a device that fails while building or running.
    fn run_causes() -> Vec<Case> {
        use GpuError::*;
        let validation = validation();
        vec![
            (
                DeviceLost {
                    adapter: s(A),
                    doing: s("running lanes"),
                    reason: s("Unknown: GPU hang"),
                },
                vec![A, "device lost", "GPU hang"],
                true,
            ),
            (
                validation,
                vec![A, "validation error", "building the kernel", "parsing"],
                false,
            ),
            (
                Internal {
                    adapter: s(A),
                    doing: s("building the kernel"),
                    text: s("driver compile failed"),
                },
                vec![A, "internal error", "driver compile failed"],
                true,
            ),
            (
                OutOfMemory {
                    adapter: s(A),
                    doing: s("running lanes"),
                    text: s("state_f"),
                },
                vec![A, "out of memory", "state_f"],
                true,
            ),
        ]
    }

    /// The causes of a run that the device's limits, its progress or the
    /// job's inputs stop.
    fn limit_and_input_causes() -> Vec<Case> {
        use GpuError::*;
        vec![
            (
                BufferTooLarge {
                    adapter: s(A),
                    what: s("cycle points"),
                    bytes: 300_000_000,
                    limit: s("max_storage_buffer_binding_size"),
                    max: 134_217_728,
                },
                vec![A, "cycle points", "300000000", "134217728"],
                true,
            ),
            (
                Stalled {
                    adapter: s(A),
                    remaining: 3,
                    lanes: 64,
                    dispatches: 12,
                    steps: 4000,
                    longest: 40_000,
                },
                vec![A, "3 of 64 lanes", "12 dispatches", "4000 steps", "40000"],
                true,
            ),
            (
                MapGrid {
                    map: s("psm inverter"),
                    reason: s("grid 10×10 differs from the motor map grid 11×11"),
                },
                vec!["psm inverter map", "10×10", "11×11"],
                false,
            ),
            (
                Job {
                    reason: s("lane 7 is not in the job (6 lanes)"),
                },
                vec!["lane 7", "6 lanes"],
                false,
            ),
            (
                Other {
                    adapter: s(A),
                    doing: s("mapping a result buffer"),
                    reason: s("BufferAsyncError"),
                },
                vec![A, "mapping a result buffer", "BufferAsyncError"],
                true,
            ),
        ]
    }

    #[test]
    fn each_message_names_its_values_once_without_a_nested_prefix() {
        for (e, names, _) in each() {
            let own = e.to_string();
            for n in names {
                assert!(own.contains(n), "{n:?} not in {own:?}");
            }
            assert!(!own.contains("GPU:"), "{own}");
            let crate_error: crate::Error = e.into();
            let shown = crate_error.to_string();
            assert_eq!(shown, format!("GPU: {own}"));
            // the CLI prints the cause chain (anyhow's {:#}): nothing twice
            let chain = format!("{:#}", anyhow::Error::new(crate_error));
            assert_eq!(chain, shown);
        }
    }

    #[test]
    fn fallback_policy_per_cause() {
        for (e, _, expected) in each() {
            assert_eq!(falls_back(&e), expected, "{e:?}");
        }
    }

    #[test]
    fn no_adapter_and_a_missing_name_say_none_found() {
        let e = GpuError::AdapterNotFound {
            name: s("x"),
            adapters: vec![],
            searched: s("searched gl"),
        };
        assert_eq!(
            e.to_string(),
            "no adapter name contains 'x' (adapters: none found; searched gl)"
        );
    }
}
