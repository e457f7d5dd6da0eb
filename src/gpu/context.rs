//! Adapter choice and the GPU context (device, queue, pipelines, layouts),
//! built once and reused for every batch of every call.
//!
//! Adapters are ranked hardware first (Vulkan, Metal, DX12; discrete before
//! integrated), then software (lavapipe through Vulkan, llvmpipe through GL);
//! `sweep::run::select` decides between a software adapter and the CPU.
//! `WGPU_BACKEND` (e.g. `gl`, `vulkan`) narrows the backends searched.

use super::{GpuError, GpuParams, GpuResult};
use crate::error::{Error, Result};
use std::sync::{Arc, Mutex};
use wgpu::{Backend, DeviceType};

/// `--backend`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum BackendChoice {
    /// A hardware GPU when there is one; else the faster of a software
    /// adapter and the CPU, measured on the job.
    #[default]
    Auto,
    /// A GPU adapter (hardware or software) or an error.
    Gpu,
    /// The CPU reference.
    Cpu,
}

/// What the adapter says about itself.
#[derive(Debug, Clone, PartialEq)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: Backend,
    pub device_type: DeviceType,
    pub driver: String,
}

impl AdapterSummary {
    fn new(a: &wgpu::Adapter) -> Self {
        let i = a.get_info();
        Self {
            name: i.name,
            backend: i.backend,
            device_type: i.device_type,
            driver: format!("{} {}", i.driver, i.driver_info).trim().to_string(),
        }
    }

    /// A software rasterizer (llvmpipe, lavapipe, SwiftShader, WARP).
    pub fn is_software(&self) -> bool {
        self.device_type == DeviceType::Cpu
    }
}

impl std::fmt::Display for AdapterSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} ({:?}, {:?}{})",
            self.name,
            self.backend,
            self.device_type,
            if self.driver.is_empty() {
                String::new()
            } else {
                format!(", {}", self.driver)
            }
        )
    }
}

/// What the device reported since the last look, by kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Reported {
    // In the order that names a batch of reports: errors after a device loss,
    // an allocation or a driver failure often only follow from it.
    Lost,
    OutOfMemory,
    Internal,
    Validation,
}

/// Errors the device reported since the last look (uncaptured errors and device loss).
#[derive(Default)]
pub(crate) struct ErrorSink {
    reports: Mutex<Vec<(Reported, String)>>,
}

impl ErrorSink {
    fn push(&self, kind: Reported, text: String) {
        let mut r = self.reports.lock().unwrap_or_else(|p| p.into_inner());
        r.push((kind, text));
    }

    /// The reports as one error on `adapter` while `doing`, every text kept.
    pub fn take(&self, adapter: &str, doing: &str) -> Option<GpuError> {
        let reports = {
            let mut r = self.reports.lock().unwrap_or_else(|p| p.into_inner());
            std::mem::take(&mut *r)
        };
        let kind = reports.iter().map(|r| r.0).min()?;
        let texts: Vec<String> = reports.into_iter().map(|r| r.1).collect();
        let (adapter, doing, text) = (adapter.to_string(), doing.to_string(), texts.join("; "));
        Some(match kind {
            Reported::Lost => GpuError::DeviceLost {
                adapter,
                doing,
                reason: text,
            },
            Reported::OutOfMemory => GpuError::OutOfMemory {
                adapter,
                doing,
                text,
            },
            Reported::Internal => GpuError::Internal {
                adapter,
                doing,
                text,
            },
            Reported::Validation => GpuError::Validation {
                adapter,
                doing,
                text,
            },
        })
    }

    /// A sink that records `device`'s uncaptured errors and its loss.
    fn install(device: &wgpu::Device) -> Arc<Self> {
        let errors = Arc::new(ErrorSink::default());
        let sink = errors.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            let kind = match &e {
                wgpu::Error::OutOfMemory { .. } => Reported::OutOfMemory,
                wgpu::Error::Validation { .. } => Reported::Validation,
                wgpu::Error::Internal { .. } => Reported::Internal,
            };
            sink.push(kind, e.to_string());
        }));
        let sink = errors.clone();
        device.set_device_lost_callback(move |reason, msg| {
            if reason != wgpu::DeviceLostReason::Destroyed {
                sink.push(Reported::Lost, format!("{reason:?}: {msg}"));
            }
        });
        errors
    }
}

/// The GPU backend, ready to run lanes.
pub struct GpuContext {
    pub adapter: AdapterSummary,
    pub params: GpuParams,
    pub(crate) device: wgpu::Device,
    pub(crate) queue: wgpu::Queue,
    pub(crate) limits: wgpu::Limits,
    pub(crate) layout: wgpu::BindGroupLayout,
    pub(crate) init_pipeline: wgpu::ComputePipeline,
    pub(crate) main_pipeline: wgpu::ComputePipeline,
    /// The hybrid lanes' entry points (shaders/hybrid.wgsl), built on first
    /// use: lavapipe takes 0.7 s to compile them, which a battery-electric
    /// sweep would otherwise pay at start-up.
    hybrid_pipelines: std::sync::OnceLock<(wgpu::ComputePipeline, wgpu::ComputePipeline)>,
    module: wgpu::ShaderModule,
    pipeline_layout: wgpu::PipelineLayout,
    pub(crate) errors: Arc<ErrorSink>,
    /// Lane-state and staging buffers of the last batch capacity, reused.
    pub(crate) state: Mutex<Option<super::dispatch::StateBuffers>>,
}

/// The names `WGPU_BACKEND` accepts (wgpu's own spellings, any case), by
/// the backend they select.
pub const WGPU_BACKEND_NAMES: &[(&str, &[&str])] = &[
    ("vulkan", &["vulkan", "vk"]),
    ("metal", &["metal", "mtl"]),
    ("dx12", &["dx12", "d3d12"]),
    ("gl", &["gl", "gles", "opengl"]),
];

fn accepted_backends() -> String {
    let names: Vec<String> = WGPU_BACKEND_NAMES
        .iter()
        .map(|(b, alias)| match &alias[1..] {
            [] => b.to_string(),
            more => format!("{b} ({})", more.join(", ")),
        })
        .collect();
    format!(
        "accepted: {}, comma-separated, any case (e.g. WGPU_BACKEND=gl for llvmpipe)",
        names.join(", ")
    )
}

/// The backends a `WGPU_BACKEND` value selects; every name must be one of
/// [`WGPU_BACKEND_NAMES`] (wgpu itself skips unknown names with a log line
/// and then finds no adapter, which blamed the GPU for a typo).
pub fn parse_wgpu_backend(value: &str) -> Result<wgpu::Backends> {
    let fail = |reason: String| Error::Env {
        var: "WGPU_BACKEND".into(),
        value: value.to_string(),
        reason,
    };
    let mut backends = wgpu::Backends::empty();
    for item in value.split(',') {
        let name = item.trim().to_lowercase();
        let found = WGPU_BACKEND_NAMES
            .iter()
            .find(|(_, alias)| alias.contains(&name.as_str()));
        backends |= match found.map(|f| f.0) {
            Some("vulkan") => wgpu::Backends::VULKAN,
            Some("metal") => wgpu::Backends::METAL,
            Some("dx12") => wgpu::Backends::DX12,
            Some(_) => wgpu::Backends::GL,
            None if name.is_empty() => {
                return Err(fail(format!(
                    "an empty backend name; {}",
                    accepted_backends()
                )))
            }
            None => {
                return Err(fail(format!(
                    "'{}' is not a wgpu backend; {}",
                    item.trim(),
                    accepted_backends()
                )))
            }
        };
    }
    Ok(backends)
}

/// The backends to search: `WGPU_BACKEND` when set (validated), else all.
pub fn search_backends() -> Result<wgpu::Backends> {
    match std::env::var("WGPU_BACKEND") {
        Ok(v) => parse_wgpu_backend(&v),
        Err(std::env::VarError::NotPresent) => Ok(wgpu::Backends::all()),
        Err(std::env::VarError::NotUnicode(v)) => Err(Error::Env {
            var: "WGPU_BACKEND".into(),
            value: v.to_string_lossy().into_owned(),
            reason: format!("not valid UTF-8; {}", accepted_backends()),
        }),
    }
}

/// How the searched backends were chosen, for a message: "WGPU_BACKEND=gl
/// limits the search to gl" or "searched vulkan, gl (WGPU_BACKEND unset)",
/// with the requested backends this build lacks on this platform.
fn searched(backends: wgpu::Backends) -> String {
    let built = wgpu::Instance::enabled_backend_features();
    let named = |have: bool| -> Vec<&str> {
        [
            (wgpu::Backends::VULKAN, "vulkan"),
            (wgpu::Backends::METAL, "metal"),
            (wgpu::Backends::DX12, "dx12"),
            (wgpu::Backends::GL, "gl"),
        ]
        .iter()
        .filter(|(b, _)| backends.contains(*b) && built.contains(*b) == have)
        .map(|(_, n)| *n)
        .collect()
    };
    let (usable, missing) = (named(true), named(false));
    let usable = if usable.is_empty() {
        "no backend".to_string()
    } else {
        usable.join(", ")
    };
    let missing = if missing.is_empty() {
        String::new()
    } else {
        format!("; {} not available on this platform", missing.join(", "))
    };
    match std::env::var("WGPU_BACKEND") {
        Ok(v) => format!("WGPU_BACKEND={v} limits the search to {usable}{missing}"),
        Err(_) => format!("searched {usable} (WGPU_BACKEND unset)"),
    }
}

/// Every adapter the enabled backends offer (respecting `WGPU_BACKEND`;
/// none when its value is not a backend, see [`search_backends`]).
pub fn adapters() -> Vec<wgpu::Adapter> {
    match search_backends() {
        Ok(b) => enumerate(b),
        Err(_) => Vec::new(),
    }
}

fn enumerate(backends: wgpu::Backends) -> Vec<wgpu::Adapter> {
    pollster::block_on(instance(backends).enumerate_adapters(backends))
}

fn instance(backends: wgpu::Backends) -> wgpu::Instance {
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    desc.backends = backends;
    // Debug layers slow llvmpipe down and are not needed for results.
    desc.flags = wgpu::InstanceFlags::empty().with_env();
    wgpu::Instance::new(desc)
}

/// Preference: hardware before software; among hardware discrete, integrated,
/// virtual; among software Vulkan (lavapipe) before GL (llvmpipe); native
/// backends before GL.
fn rank(a: &AdapterSummary) -> (u8, u8) {
    let kind = match a.device_type {
        DeviceType::DiscreteGpu => 0,
        DeviceType::IntegratedGpu => 1,
        DeviceType::VirtualGpu => 2,
        DeviceType::Other => 3,
        DeviceType::Cpu => 4,
    };
    let backend = match a.backend {
        Backend::Vulkan | Backend::Metal | Backend::Dx12 => 0,
        Backend::Gl => 1,
        _ => 2,
    };
    (kind, backend)
}

impl GpuContext {
    /// The best adapter (see `select`) whose name contains `name_filter`, with
    /// its device and pipelines.
    pub fn new(name_filter: Option<&str>, params: &GpuParams) -> Result<Self> {
        params.validate()?;
        let backends = search_backends()?;
        let mut found: Vec<(wgpu::Adapter, AdapterSummary)> = enumerate(backends)
            .into_iter()
            .map(|a| {
                let s = AdapterSummary::new(&a);
                (a, s)
            })
            .collect();
        let all: Vec<String> = found.iter().map(|(_, s)| s.to_string()).collect();
        if let Some(f) = name_filter {
            let f = f.to_lowercase();
            found.retain(|(_, s)| s.name.to_lowercase().contains(&f));
        }
        found.sort_by_key(|(_, s)| rank(s));
        let mut tried = Vec::new();
        for (a, s) in found {
            match Self::with_adapter(a, s, params) {
                Ok(ctx) => return Ok(ctx),
                Err(e) => tried.push(e),
            }
        }
        let searched = searched(backends);
        Err(Error::Gpu(match (name_filter, tried.is_empty()) {
            (Some(name), true) => GpuError::AdapterNotFound {
                name: name.to_string(),
                adapters: all,
                searched,
            },
            (None, true) => GpuError::NoAdapter { searched },
            _ => GpuError::NoUsableAdapter { searched, tried },
        }))
    }

    fn with_adapter(
        adapter: wgpu::Adapter,
        summary: AdapterSummary,
        params: &GpuParams,
    ) -> GpuResult<Self> {
        let name = summary.to_string();
        let limits = kernel_limits(&adapter, &name, params)?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("tractor-sweep"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::DeviceRequest {
            adapter: name.clone(),
            reason: e.to_string(),
        })?;
        let errors = ErrorSink::install(&device);
        let layout = super::dispatch::bind_group_layout(&device);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("lane.wgsl"),
            source: wgpu::ShaderSource::Wgsl(super::LANE_WGSL.into()),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lane"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline =
            |entry: &str| make_pipeline(&device, &pipeline_layout, &module, entry, params);
        let init_pipeline = pipeline("lane_init");
        let main_pipeline = pipeline("lane_main");
        settle(&device, &errors, &name, "building the kernel")?;
        Ok(Self {
            adapter: summary,
            params: params.clone(),
            device,
            queue,
            limits,
            layout,
            init_pipeline,
            main_pipeline,
            hybrid_pipelines: std::sync::OnceLock::new(),
            module,
            pipeline_layout,
            errors,
            state: Mutex::new(None),
        })
    }

    /// `hybrid_init` and `hybrid_main`, built the first time a hybrid batch runs.
    pub(crate) fn hybrid_pipelines(
        &self,
    ) -> GpuResult<&(wgpu::ComputePipeline, wgpu::ComputePipeline)> {
        if let Some(p) = self.hybrid_pipelines.get() {
            return Ok(p);
        }
        let make = |entry: &str| {
            make_pipeline(
                &self.device,
                &self.pipeline_layout,
                &self.module,
                entry,
                &self.params,
            )
        };
        let pair = (make("hybrid_init"), make("hybrid_main"));
        let doing = "building the hybrid kernel";
        settle(&self.device, &self.errors, &self.adapter.name, doing)?;
        Ok(self.hybrid_pipelines.get_or_init(|| pair))
    }

    /// Most lanes one batch may hold: workgroups per dimension, storage binding
    /// size of the lane state, and `max_batch_lanes`.
    pub fn batch_capacity(&self) -> usize {
        let wg = u64::from(self.params.workgroup_size);
        let by_groups = u64::from(self.limits.max_compute_workgroups_per_dimension) * wg;
        let bytes_per_lane = 4 * u64::from(super::state::f32_count());
        let by_binding = self
            .limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size)
            / bytes_per_lane;
        let mut cap = by_groups.min(by_binding).min(1 << 20);
        if self.params.max_batch_lanes > 0 {
            cap = cap.min(u64::from(self.params.max_batch_lanes));
        }
        cap.max(1) as usize
    }

    /// The error the device reported while `doing`, if any.
    pub(crate) fn check_errors(&self, doing: &str) -> GpuResult<()> {
        match self.errors.take(&self.adapter.name, doing) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

/// The adapter's limits, after checking it has what the kernel needs
/// (compute shaders, storage buffers, workgroup size, texture layers, globals).
fn kernel_limits(
    adapter: &wgpu::Adapter,
    name: &str,
    params: &GpuParams,
) -> GpuResult<wgpu::Limits> {
    let caps = adapter.get_downlevel_capabilities();
    if !caps.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS) {
        return Err(GpuError::MissingFeature {
            adapter: name.to_string(),
            feature: "compute shader".into(),
        });
    }
    let limits = adapter.limits();
    let wg = u64::from(params.workgroup_size);
    for (limit, offered, needed) in [
        (
            "max_storage_buffers_per_shader_stage",
            limits.max_storage_buffers_per_shader_stage.into(),
            8,
        ),
        (
            "max_compute_workgroup_size_x",
            limits.max_compute_workgroup_size_x.into(),
            wg,
        ),
        (
            "max_compute_invocations_per_workgroup",
            limits.max_compute_invocations_per_workgroup.into(),
            wg,
        ),
        (
            "max_texture_array_layers",
            limits.max_texture_array_layers.into(),
            super::layout::texture_layers().into(),
        ),
        (
            "max_uniform_buffer_binding_size",
            limits.max_uniform_buffer_binding_size,
            std::mem::size_of::<super::layout::GpuGlobals>() as u64,
        ),
    ] {
        if offered < needed {
            return Err(GpuError::MissingLimit {
                adapter: name.to_string(),
                limit: limit.into(),
                needed,
                offered,
                needed_by: "the kernel".into(),
            });
        }
    }
    Ok(limits)
}

/// Waits for the device, then returns what it reported while `doing`.
fn settle(device: &wgpu::Device, errors: &ErrorSink, adapter: &str, doing: &str) -> GpuResult<()> {
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| GpuError::Other {
            adapter: adapter.to_string(),
            doing: format!("waiting for the device while {doing}"),
            reason: e.to_string(),
        })?;
    match errors.take(adapter, doing) {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// One entry point of the kernel with the workgroup size as its override.
fn make_pipeline(
    device: &wgpu::Device,
    layout: &wgpu::PipelineLayout,
    module: &wgpu::ShaderModule,
    entry: &str,
    params: &GpuParams,
) -> wgpu::ComputePipeline {
    let constants = [("WORKGROUP_SIZE", f64::from(params.workgroup_size))];
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(layout),
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants: &constants,
            zero_initialize_workgroup_memory: false,
        },
        cache: None,
    })
}
