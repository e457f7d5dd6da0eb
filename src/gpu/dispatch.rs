//! Running lanes on the GPU: the job's constant data (candidates, cycles, maps)
//! uploaded once per call, lanes cut into batches that fit the device, each
//! batch stepped in dispatches of `steps_per_dispatch` steps until the
//! done-counter says every lane finished, then the lane state read back and
//! turned into `LaneMetrics` in f64 exactly as `simulate` finishes a lane.
//!
//! Lanes run sorted by (cycle, candidate) so the invocations of a workgroup
//! read the same cycle and finish at about the same time.

use super::context::GpuContext;
use super::layout::{self, GpuBatch, GpuCycle, GpuDrivetrain, GpuGlobals, GpuGrid, GpuHybrid};
use super::state::{self, ReadBack};
use super::{GpuError, GpuResult};
use crate::batch::LaneBatch;
use crate::error::Result;
use crate::maps::{Library, MachineMaps, MachineType};
use crate::model::hybrid::lane::finish_hybrid;
use crate::model::lane::Vehicle;
use crate::model::metrics::LaneMetrics;
use crate::params::SimParams;
use std::sync::{Arc, Mutex};

/// A GPU run that stopped: the lanes finished before the error, and the error.
#[derive(Debug)]
pub struct GpuFailure {
    /// (lane index, metrics) of every lane finished before the failure.
    pub done: Vec<(usize, LaneMetrics)>,
    pub error: GpuError,
}

impl std::fmt::Display for GpuFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} ({} lanes had finished)", self.error, self.done.len())
    }
}

// No `source()`: the message already holds the error, and a cause-chain
// printer would show it twice.
impl std::error::Error for GpuFailure {}

fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn uniform(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn maps_texture(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2Array,
            multisampled: false,
        },
        count: None,
    }
}

/// The explicit layout of `@group(0)` of `lane.wgsl`.
pub(crate) fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("lane"),
        entries: &[
            uniform(0),
            uniform(1),
            storage(2, true),
            storage(3, true),
            storage(4, true),
            storage(5, true),
            maps_texture(6),
            storage(7, false),
            storage(8, false),
            storage(9, false),
            storage(10, true),
        ],
    })
}

/// Lane-state buffers for up to `capacity` lanes, with their staging copies.
pub(crate) struct StateBuffers {
    capacity: usize,
    batch: wgpu::Buffer,
    lanes: wgpu::Buffer,
    state_f: wgpu::Buffer,
    state_u: wgpu::Buffer,
    done: wgpu::Buffer,
    done_staging: wgpu::Buffer,
    state_f_staging: wgpu::Buffer,
    state_u_staging: wgpu::Buffer,
}

fn buffer(
    device: &wgpu::Device,
    label: &str,
    size: u64,
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16).next_multiple_of(16),
        usage,
        mapped_at_creation: false,
    })
}

impl StateBuffers {
    fn new(device: &wgpu::Device, capacity: usize) -> Self {
        use wgpu::BufferUsages as U;
        let n = capacity as u64;
        let f_bytes = n * 4 * u64::from(state::f32_count());
        let u_bytes = n * 4 * u64::from(state::u32_count());
        Self {
            capacity,
            batch: buffer(device, "batch", 16, U::UNIFORM | U::COPY_DST),
            lanes: buffer(device, "lanes", n * 8, U::STORAGE | U::COPY_DST),
            state_f: buffer(device, "state_f", f_bytes, U::STORAGE | U::COPY_SRC),
            state_u: buffer(device, "state_u", u_bytes, U::STORAGE | U::COPY_SRC),
            done: buffer(device, "done", 4, U::STORAGE | U::COPY_SRC | U::COPY_DST),
            done_staging: buffer(device, "done_staging", 4, U::MAP_READ | U::COPY_DST),
            state_f_staging: buffer(
                device,
                "state_f_staging",
                f_bytes,
                U::MAP_READ | U::COPY_DST,
            ),
            state_u_staging: buffer(
                device,
                "state_u_staging",
                u_bytes,
                U::MAP_READ | U::COPY_DST,
            ),
        }
    }
}

/// The job's constant data on the device.
struct JobBuffers {
    globals: wgpu::Buffer,
    candidates: wgpu::Buffer,
    /// `GpuHybrid` per candidate (zeros for battery-electric ones).
    hybrids: wgpu::Buffer,
    /// Each candidate's hybrid train, for finishing its lanes in f64.
    trains: Vec<Option<crate::model::hybrid::lane::HybridTrain>>,
    cycles: wgpu::Buffer,
    points: wgpu::Buffer,
    maps_view: wgpu::TextureView,
    cycle_params: Vec<GpuCycle>,
    /// Each cycle's distance in f64 (the CPU's `distance_m.min(x)`).
    distance_m: Vec<f64>,
    dt_s: f64,
    aux_electric_kw: f64,
}

/// All maps of one machine on one grid (the CPU computes one cell for all of them).
fn machine_grid(m: &MachineMaps, t: MachineType) -> GpuResult<GpuGrid> {
    let g = m.motor.grid;
    for (name, map) in [
        ("inverter", &m.inverter),
        ("gearbox 1", &m.gearbox[0]),
        ("gearbox 2", &m.gearbox[1]),
    ] {
        if map.grid != g {
            return Err(GpuError::MapGrid {
                map: format!("{t} {name}"),
                reason: format!(
                    "grid {:?} differs from the motor map grid {g:?} (one texel holds a \
                     machine's four maps)",
                    map.grid
                ),
            });
        }
    }
    gpu_grid(g, &t.to_string())
}

/// A map grid as the kernel's block; a grid needs 2 points each way.
fn gpu_grid(g: crate::maps::grid::Grid, map: &str) -> GpuResult<GpuGrid> {
    if g.n_speed < 2 || g.n_torque < 2 {
        return Err(GpuError::MapGrid {
            map: map.to_string(),
            reason: format!("grid {g:?} has fewer than 2 points"),
        });
    }
    Ok(GpuGrid {
        n_speed: g.n_speed as u32,
        n_torque: g.n_torque as u32,
        speed_step_rpm: g.speed_step_rpm as f32,
        torque_step_nm: g.torque_step_nm as f32,
    })
}

fn engine_grid(e: &crate::maps::engine::EngineMap) -> GpuResult<GpuGrid> {
    gpu_grid(e.grid, "engine")
}

/// The grids of the three map sets (psm, im, engine), each within the
/// adapter's texture size (a device limit: the CPU takes any grid).
fn map_grids(ctx: &GpuContext, lib: &Library) -> GpuResult<[GpuGrid; layout::MAP_SETS]> {
    let grids = [
        machine_grid(&lib.psm, MachineType::Psm)?,
        machine_grid(&lib.im, MachineType::Im)?,
        engine_grid(&lib.engine)?,
    ];
    let offered = ctx.limits.max_texture_dimension_2d;
    for (g, map) in grids.iter().zip(["psm", "im", "engine"]) {
        if g.n_speed.max(g.n_torque) > offered {
            return Err(GpuError::MissingLimit {
                adapter: ctx.adapter.name.clone(),
                limit: "max_texture_dimension_2d".into(),
                needed: g.n_speed.max(g.n_torque).into(),
                offered: offered.into(),
                needed_by: format!("the {map} map grid {}×{}", g.n_speed, g.n_torque),
            });
        }
    }
    Ok(grids)
}

/// The texels of the maps texture, `w` × `h` per layer (see `layout::LAYER_*`).
fn map_texels(lib: &Library, w: usize, h: usize, layers: u32) -> Vec<[f32; 4]> {
    let mut texels = vec![[0.0f32; 4]; w * h * layers as usize];
    for t in MachineType::ALL {
        let m = lib.machine(t);
        let base = t.index() * layout::LAYERS_PER_MACHINE as usize;
        let plane = &mut texels[(base + layout::LAYER_MAPS as usize) * w * h..][..w * h];
        let channels = [
            (layout::CHANNEL_MOTOR, &m.motor),
            (layout::CHANNEL_INVERTER, &m.inverter),
            (layout::CHANNEL_GEARBOX, &m.gearbox[0]),
            (layout::CHANNEL_GEARBOX + 1, &m.gearbox[1]),
        ];
        for (ch, map) in channels {
            let n = map.grid.n_speed;
            for j in 0..map.grid.n_torque {
                for i in 0..n {
                    plane[j * w + i][ch as usize] = map.eta[j * n + i] as f32;
                }
            }
        }
        let plane = &mut texels[(base + layout::LAYER_ENVELOPE as usize) * w * h..][..w * h];
        for (i, &t) in m.motor.torque_max_nm.iter().enumerate() {
            plane[i][0] = t as f32;
        }
    }
    // The engine map: η_d in channel 0 of its maps layer, its full load in its envelope layer.
    let e = &lib.engine;
    let base = layout::ENGINE_MAP as usize * layout::LAYERS_PER_MACHINE as usize;
    let plane = &mut texels[(base + layout::LAYER_MAPS as usize) * w * h..][..w * h];
    let n = e.grid.n_speed;
    for j in 0..e.grid.n_torque {
        for i in 0..n {
            plane[j * w + i][0] = e.eta[j * n + i] as f32;
        }
    }
    let plane = &mut texels[(base + layout::LAYER_ENVELOPE as usize) * w * h..][..w * h];
    for (i, &t) in e.torque_max_nm.iter().enumerate() {
        plane[i][0] = t as f32;
    }
    texels
}

/// The maps as one Rgba32Float 2-D array texture (see `layout::LAYER_*`): one
/// fetch reads the four maps of a machine at a grid point.
fn maps_texture_view(
    ctx: &GpuContext,
    lib: &Library,
) -> GpuResult<(wgpu::TextureView, [GpuGrid; layout::MAP_SETS])> {
    let grids = map_grids(ctx, lib)?;
    let width = grids.iter().map(|g| g.n_speed).max().unwrap_or(2);
    let height = grids.iter().map(|g| g.n_torque).max().unwrap_or(2);
    let layers = layout::texture_layers();
    let size = wgpu::Extent3d {
        width,
        height,
        depth_or_array_layers: layers,
    };
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("maps"),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba32Float,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let texels = map_texels(lib, width as usize, height as usize, layers);
    ctx.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: &texture,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        bytemuck::cast_slice(&texels),
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(width * 16),
            rows_per_image: Some(height),
        },
        size,
    );
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("maps"),
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    Ok((view, grids))
}

/// Globals and the maps texture (shared by the lane kernel and the test kernel).
pub(crate) fn constants(
    ctx: &GpuContext,
    lib: &Library,
    vehicle: &Vehicle,
    sim: &SimParams,
) -> GpuResult<(wgpu::Buffer, wgpu::TextureView)> {
    let (view, grids) = maps_texture_view(ctx, lib)?;
    let g = GpuGlobals::new(vehicle, sim, grids);
    let globals = ctx.upload(
        "globals",
        bytemuck::bytes_of(&g),
        wgpu::BufferUsages::UNIFORM,
    );
    Ok((globals, view))
}

impl GpuContext {
    pub(crate) fn upload(
        &self,
        label: &str,
        data: &[u8],
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        let b = buffer(
            &self.device,
            label,
            data.len() as u64,
            usage | wgpu::BufferUsages::COPY_DST,
        );
        if !data.is_empty() {
            let mut padded = data.to_vec();
            padded.resize(data.len().next_multiple_of(4), 0);
            self.queue.write_buffer(&b, 0, &padded);
        }
        b
    }

    fn job_buffers(&self, job: &LaneBatch) -> GpuResult<JobBuffers> {
        let (globals, maps_view) = constants(self, job.lib, &job.vehicle, &job.sim)?;
        let trains: Vec<_> = job
            .candidates
            .iter()
            .map(|c| c.drivetrain(job.lib, &job.vehicle))
            .collect();
        let cands: Vec<GpuDrivetrain> = trains.iter().map(GpuDrivetrain::new).collect();
        let mut hybrids: Vec<GpuHybrid> = trains
            .iter()
            .map(|t| match &t.hybrid {
                Some(h) => GpuHybrid::new(t, h, job.lib, job.sim.aux_electric_kw),
                None => bytemuck::Zeroable::zeroed(),
            })
            .collect();
        if hybrids.is_empty() {
            hybrids.push(bytemuck::Zeroable::zeroed());
        }
        let mut offset = 0u32;
        let mut cycle_params = Vec::with_capacity(job.cycles.len());
        let mut points: Vec<[f32; 4]> = Vec::new();
        for c in job.cycles {
            if c.points.len() < 2 {
                return Err(GpuError::Job {
                    reason: format!(
                        "cycle '{}' has {} demand points, the kernel needs 2",
                        c.name,
                        c.points.len()
                    ),
                });
            }
            cycle_params.push(GpuCycle::new(c, offset, &job.sim));
            offset += c.points.len() as u32;
            points.extend(c.points.iter().map(|p| p.map(|v| v as f32)));
        }
        let max_binding = self.limits.max_storage_buffer_binding_size;
        for (what, bytes) in [
            ("candidates", std::mem::size_of_val(cands.as_slice())),
            ("hybrid trains", std::mem::size_of_val(hybrids.as_slice())),
            ("cycle points", std::mem::size_of_val(points.as_slice())),
        ] {
            if bytes as u64 > max_binding {
                return Err(GpuError::BufferTooLarge {
                    adapter: self.adapter.name.clone(),
                    what: what.into(),
                    bytes: bytes as u64,
                    limit: "max_storage_buffer_binding_size".into(),
                    max: max_binding,
                });
            }
        }
        use wgpu::BufferUsages as U;
        Ok(JobBuffers {
            globals,
            candidates: self.upload("candidates", bytemuck::cast_slice(&cands), U::STORAGE),
            hybrids: self.upload("hybrids", bytemuck::cast_slice(&hybrids), U::STORAGE),
            trains: trains.into_iter().map(|t| t.hybrid).collect(),
            cycles: self.upload("cycles", bytemuck::cast_slice(&cycle_params), U::STORAGE),
            points: self.upload("points", bytemuck::cast_slice(&points), U::STORAGE),
            maps_view,
            cycle_params,
            distance_m: job.cycles.iter().map(|c| c.distance_m).collect(),
            dt_s: job.sim.dt_s,
            aux_electric_kw: job.sim.aux_electric_kw,
        })
    }

    /// Maps `size` bytes of a MAP_READ buffer, copies them out, unmaps.
    pub(crate) fn read_back(&self, staging: &wgpu::Buffer, size: u64) -> GpuResult<Vec<u8>> {
        let other = |doing: &str, reason: String| GpuError::Other {
            adapter: self.adapter.name.clone(),
            doing: doing.to_string(),
            reason,
        };
        let slice = staging.slice(..size);
        let status: Arc<Mutex<Option<std::result::Result<(), wgpu::BufferAsyncError>>>> =
            Arc::default();
        let s = status.clone();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            *s.lock().unwrap_or_else(|p| p.into_inner()) = Some(r);
        });
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| other("waiting for the device", e.to_string()))?;
        self.check_errors("running lanes")?;
        match status.lock().unwrap_or_else(|p| p.into_inner()).take() {
            Some(Ok(())) => {}
            Some(Err(e)) => return Err(other("mapping a result buffer", e.to_string())),
            None => {
                return Err(other(
                    "mapping a result buffer",
                    "not mapped after waiting".into(),
                ))
            }
        }
        let bytes = slice
            .get_mapped_range()
            .map_err(|e| other("reading a result buffer", e.to_string()))?
            .to_vec();
        staging.unmap();
        Ok(bytes)
    }

    /// Runs `lanes` (indices into `job`, l = candidate·n_cycles + cycle) and
    /// returns their metrics in the order given. `progress` gets the number of
    /// lanes just finished. On a device error the lanes of the batches finished
    /// before it come back with the error.
    pub fn run_lanes(
        &self,
        job: &LaneBatch,
        lanes: &[usize],
        progress: &(dyn Fn(usize) + Sync),
    ) -> std::result::Result<Vec<LaneMetrics>, Box<GpuFailure>> {
        let mut done: Vec<(usize, LaneMetrics)> = Vec::with_capacity(lanes.len());
        let fail =
            |done: Vec<(usize, LaneMetrics)>, error: GpuError| Box::new(GpuFailure { done, error });
        if lanes.is_empty() {
            return Ok(Vec::new());
        }
        if let Some(&bad) = lanes.iter().find(|&&l| l >= job.n_lanes()) {
            let reason = format!("lane {bad} is not in the job ({} lanes)", job.n_lanes());
            return Err(fail(done, GpuError::Job { reason }));
        }
        let jb = match self.job_buffers(job) {
            Ok(j) => j,
            Err(e) => return Err(fail(done, e)),
        };
        let capacity = self.batch_capacity().min(lanes.len());
        let mut cached = self.state.lock().unwrap_or_else(|p| p.into_inner());
        if cached.as_ref().is_none_or(|s| s.capacity < capacity) {
            *cached = Some(StateBuffers::new(&self.device, capacity));
        }
        let sb = cached.as_ref().expect("state buffers were just made");
        let bind_group = self.lane_bind_group(&jb, sb);
        if let Err(e) = self.check_errors("binding the job's buffers") {
            return Err(fail(done, e));
        }
        let mut results = vec![LaneMetrics::default(); lanes.len()];
        let (electric, hybrid) = lane_order(job, lanes, &jb);
        // Hybrid lanes run their own entry points: batches hold one kind only.
        let chunks = electric
            .chunks(capacity)
            .map(|c| (c, false))
            .chain(hybrid.chunks(capacity).map(|c| (c, true)));
        for (chunk, is_hybrid) in chunks {
            let ids: Vec<[u32; 2]> = chunk
                .iter()
                .map(|&k| {
                    let (c, y) = job.lane(lanes[k]);
                    [c as u32, y as u32]
                })
                .collect();
            match self.run_batch(sb, &bind_group, &jb, &ids, is_hybrid, progress) {
                Ok(metrics) => {
                    for (&k, m) in chunk.iter().zip(metrics) {
                        results[k] = m;
                        done.push((lanes[k], m));
                    }
                }
                Err(e) => return Err(fail(done, e)),
            }
        }
        Ok(results)
    }

    /// The bind group of `@group(0)` for a job's buffers and the lane state.
    fn lane_bind_group(&self, jb: &JobBuffers, sb: &StateBuffers) -> wgpu::BindGroup {
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("lane"),
            layout: &self.layout,
            entries: &[
                entry(0, &jb.globals),
                entry(1, &sb.batch),
                entry(2, &jb.candidates),
                entry(3, &jb.cycles),
                entry(4, &sb.lanes),
                entry(5, &jb.points),
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: wgpu::BindingResource::TextureView(&jb.maps_view),
                },
                entry(7, &sb.state_f),
                entry(8, &sb.state_u),
                entry(9, &sb.done),
                entry(10, &jb.hybrids),
            ],
        })
    }

    /// Steps per dispatch for a batch: llvmpipe caps the loop iterations of
    /// one invocation at 65,535, inner loops included, so lanes with an
    /// iterative tire inverse (LuGre, a Magic Formula with E ≠ 1: up to ~100
    /// per step) and hybrid lanes (the engine's speed grid, the CVT's ratios)
    /// get shorter dispatches.
    fn batch_steps(&self, jb: &JobBuffers, ids: &[[u32; 2]], hybrid: bool) -> u32 {
        let iterative = ids.iter().any(|id| {
            let c = &jb.cycle_params[id[1] as usize];
            c.tire_model == 2 || (c.tire_model == 1 && c.tire.e != 1.0)
        });
        if hybrid {
            self.params
                .steps_per_dispatch
                .min(HYBRID_STEPS_PER_DISPATCH)
        } else if iterative {
            self.params
                .steps_per_dispatch
                .min(ITERATIVE_TIRE_STEPS_PER_DISPATCH)
        } else {
            self.params.steps_per_dispatch
        }
    }

    fn run_batch(
        &self,
        sb: &StateBuffers,
        bind_group: &wgpu::BindGroup,
        jb: &JobBuffers,
        ids: &[[u32; 2]],
        hybrid: bool,
        progress: &(dyn Fn(usize) + Sync),
    ) -> GpuResult<Vec<LaneMetrics>> {
        let n = ids.len() as u32;
        let steps = self.batch_steps(jb, ids, hybrid);
        let (init, main) = if hybrid {
            let (i, m) = self.hybrid_pipelines()?;
            (i, m)
        } else {
            (&self.init_pipeline, &self.main_pipeline)
        };
        self.queue
            .write_buffer(&sb.lanes, 0, bytemuck::cast_slice(ids));
        let batch = GpuBatch {
            n_lanes: n,
            steps,
            stride: n,
            _pad0: 0,
        };
        self.queue
            .write_buffer(&sb.batch, 0, bytemuck::bytes_of(&batch));
        let longest = ids
            .iter()
            .map(|id| jb.cycle_params[id[1] as usize].max_steps)
            .max()
            .unwrap_or(0);
        let pass = Passes {
            sb,
            bind_group,
            init,
            main,
            n,
            steps,
            longest,
        };
        self.step_until_done(&pass, progress)?;
        self.read_lanes(sb, jb, ids)
    }

    /// Dispatches until the done-counter reaches the batch's lanes, or fails
    /// as `Stalled` after more dispatches than its longest lane needs.
    fn step_until_done(&self, p: &Passes, progress: &(dyn Fn(usize) + Sync)) -> GpuResult<()> {
        let groups = p.n.div_ceil(self.params.workgroup_size);
        let max_dispatches = u64::from(p.longest.div_ceil(p.steps)) + 2;
        let mut dispatched = 0u64;
        let mut reported = 0u32;
        let mut first = true;
        loop {
            let mut enc = self
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("lanes"),
                });
            if first {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("lane_init"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(p.init);
                pass.set_bind_group(0, p.bind_group, &[]);
                pass.dispatch_workgroups(groups, 1, 1);
                first = false;
            }
            for _ in 0..self.params.dispatches_per_check {
                enc.clear_buffer(&p.sb.done, 0, None);
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("lane_main"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(p.main);
                pass.set_bind_group(0, p.bind_group, &[]);
                pass.dispatch_workgroups(groups, 1, 1);
                dispatched += 1;
            }
            enc.copy_buffer_to_buffer(&p.sb.done, 0, &p.sb.done_staging, 0, 4);
            self.queue.submit(Some(enc.finish()));
            let bytes = self.read_back(&p.sb.done_staging, 4)?;
            let count = u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
            if count > reported {
                progress((count - reported) as usize);
                reported = count;
            }
            if count >= p.n {
                return Ok(());
            }
            if dispatched > max_dispatches {
                return Err(GpuError::Stalled {
                    adapter: self.adapter.name.clone(),
                    remaining: p.n - count,
                    lanes: p.n,
                    dispatches: dispatched,
                    steps: p.steps,
                    longest: p.longest,
                });
            }
        }
    }

    /// The batch's lane state read back and finished in f64.
    fn read_lanes(
        &self,
        sb: &StateBuffers,
        jb: &JobBuffers,
        ids: &[[u32; 2]],
    ) -> GpuResult<Vec<LaneMetrics>> {
        let n = ids.len() as u32;
        let f_bytes = u64::from(n) * 4 * u64::from(state::f32_count());
        let u_bytes = u64::from(n) * 4 * u64::from(state::u32_count());
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("read"),
            });
        enc.copy_buffer_to_buffer(&sb.state_f, 0, &sb.state_f_staging, 0, f_bytes);
        enc.copy_buffer_to_buffer(&sb.state_u, 0, &sb.state_u_staging, 0, u_bytes);
        self.queue.submit(Some(enc.finish()));
        let fb = self.read_back(&sb.state_f_staging, f_bytes)?;
        let ub = self.read_back(&sb.state_u_staging, u_bytes)?;
        let rb = ReadBack {
            f: bytemuck::cast_slice(&fb),
            u: bytemuck::cast_slice(&ub),
            stride: n as usize,
        };
        Ok(ids
            .iter()
            .enumerate()
            .map(|(l, id)| {
                let mut m = finish_lane(&rb, l, id[1] as usize, jb);
                if let Some(h) = &jb.trains[id[0] as usize] {
                    let (hs, sums) = rb.hybrid(l);
                    finish_hybrid(&mut m, &sums, &hs, h, jb.dt_s);
                }
                m
            })
            .collect())
    }
}

/// A batch's pipelines, buffers and sizes, for `step_until_done`.
struct Passes<'a> {
    sb: &'a StateBuffers,
    bind_group: &'a wgpu::BindGroup,
    init: &'a wgpu::ComputePipeline,
    main: &'a wgpu::ComputePipeline,
    n: u32,
    steps: u32,
    longest: u32,
}

/// The positions in `lanes` of the battery-electric and of the hybrid lanes,
/// each sorted by (cycle, candidate) so a workgroup's invocations read the
/// same cycle and finish at about the same time.
fn lane_order(job: &LaneBatch, lanes: &[usize], jb: &JobBuffers) -> (Vec<usize>, Vec<usize>) {
    let n_cycles = job.cycles.len();
    let mut order: Vec<usize> = (0..lanes.len()).collect();
    order.sort_by_key(|&k| (lanes[k] % n_cycles, lanes[k] / n_cycles, k));
    let (hybrid, electric): (Vec<usize>, Vec<usize>) = order
        .iter()
        .partition(|&&k| jb.trains[job.lane(lanes[k]).0].is_some());
    (electric, hybrid)
}

fn entry(binding: u32, b: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: b.as_entire_binding(),
    }
}

/// The metrics of lane `l` from its state: the sums in f64, finished by the
/// same `LaneSums::finish` as the CPU loop.
fn finish_lane(rb: &ReadBack, l: usize, cycle: usize, jb: &JobBuffers) -> LaneMetrics {
    let (x, last_frac, sums) = rb.lane(l);
    // Completion as the device decided it, in f32.
    let completed = (x as f32) >= jb.cycle_params[cycle].distance_m;
    let mut m = sums.finish(
        x,
        last_frac,
        jb.distance_m[cycle],
        jb.dt_s,
        jb.aux_electric_kw,
    );
    m.completed = completed;
    m
}

/// Ids of the test entry point's functions (`TF_*` in test_functions.wgsl;
/// tests/shaders.rs checks the names and values agree).
#[doc(hidden)]
#[repr(u32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TestFn {
    MobilityNumber = 0,
    MultipassConeIndex = 1,
    TractionAmplitude = 2,
    GrossTractionRatio = 3,
    SlipForTraction = 4,
    MotionResistanceRatio = 5,
    WheelSpeedForSlip = 6,
    TireLoads = 7,
    DragForce = 8,
    GridCell = 9,
    Bilinear = 10,
    EnvelopeTorqueMax = 11,
    ChainEfficiency = 12,
    WheelTorque = 13,
    GearForSpeed = 14,
    MotorSpeedRpm = 15,
    PreviewAcceleration = 16,
    IntegrateError = 17,
    Throttle = 18,
    AxleSlip = 19,
    GroupSlip = 20,
    KahanAdd = 21,
    Signum = 22,
    SlipForTractionAmplitude = 23,
    TireLoadsSinCos = 24,
    BatteryPower = 25,
    MechanicalEfficiencyAt = 26,
    WheelLoads = 27,
    UnitLimit = 28,
    Driver = 29,
    Tires = 30,
    Vehicle = 31,
    SlipControl = 32,
    MagicFormulaRatio = 33,
    MagicFormulaSlip = 34,
    LugreRatio = 35,
    LugrePeak = 36,
    LugreSlip = 37,
    ShepherdOcv = 38,
    BatteryCurrentForPower = 39,
    SocStep = 40,
    EngineTorqueStep = 41,
    FuelMassFlow = 42,
    SupervisorMode = 43,
    SupervisorGeneratorPower = 44,
    AmtGear = 45,
    StageOutputTorque = 46,
    StageInputTorque = 47,
    Couple = 48,
    CvtChoose = 49,
    SingleSplit = 50,
    GeneratorShaftTorqueMax = 51,
    GeneratorElectricPower = 52,
    MachineEta = 53,
    GeneratorElectric = 54,
    MotorTorqueForWheel = 55,
    EngineTorqueMax = 56,
    EngineEfficiency = 57,
    FuelAtPoint = 58,
    BestOperatingPointWithin = 59,
    TireGains = 60,
    NextGroupSpeed = 61,
    SlipPerN = 62,
}

impl TestFn {
    pub const ALL: [TestFn; 63] = [
        TestFn::MobilityNumber,
        TestFn::MultipassConeIndex,
        TestFn::TractionAmplitude,
        TestFn::GrossTractionRatio,
        TestFn::SlipForTraction,
        TestFn::MotionResistanceRatio,
        TestFn::WheelSpeedForSlip,
        TestFn::TireLoads,
        TestFn::DragForce,
        TestFn::GridCell,
        TestFn::Bilinear,
        TestFn::EnvelopeTorqueMax,
        TestFn::ChainEfficiency,
        TestFn::WheelTorque,
        TestFn::GearForSpeed,
        TestFn::MotorSpeedRpm,
        TestFn::PreviewAcceleration,
        TestFn::IntegrateError,
        TestFn::Throttle,
        TestFn::AxleSlip,
        TestFn::GroupSlip,
        TestFn::KahanAdd,
        TestFn::Signum,
        TestFn::SlipForTractionAmplitude,
        TestFn::TireLoadsSinCos,
        TestFn::BatteryPower,
        TestFn::MechanicalEfficiencyAt,
        TestFn::WheelLoads,
        TestFn::UnitLimit,
        TestFn::Driver,
        TestFn::Tires,
        TestFn::Vehicle,
        TestFn::SlipControl,
        TestFn::MagicFormulaRatio,
        TestFn::MagicFormulaSlip,
        TestFn::LugreRatio,
        TestFn::LugrePeak,
        TestFn::LugreSlip,
        TestFn::ShepherdOcv,
        TestFn::BatteryCurrentForPower,
        TestFn::SocStep,
        TestFn::EngineTorqueStep,
        TestFn::FuelMassFlow,
        TestFn::SupervisorMode,
        TestFn::SupervisorGeneratorPower,
        TestFn::AmtGear,
        TestFn::StageOutputTorque,
        TestFn::StageInputTorque,
        TestFn::Couple,
        TestFn::CvtChoose,
        TestFn::SingleSplit,
        TestFn::GeneratorShaftTorqueMax,
        TestFn::GeneratorElectricPower,
        TestFn::MachineEta,
        TestFn::GeneratorElectric,
        TestFn::MotorTorqueForWheel,
        TestFn::EngineTorqueMax,
        TestFn::EngineEfficiency,
        TestFn::FuelAtPoint,
        TestFn::BestOperatingPointWithin,
        TestFn::TireGains,
        TestFn::NextGroupSpeed,
        TestFn::SlipPerN,
    ];
    /// The WGSL constant naming it.
    pub fn wgsl_name(self) -> &'static str {
        match self {
            TestFn::MobilityNumber => "TF_MOBILITY_NUMBER",
            TestFn::MultipassConeIndex => "TF_MULTIPASS_CONE_INDEX",
            TestFn::TractionAmplitude => "TF_TRACTION_AMPLITUDE",
            TestFn::GrossTractionRatio => "TF_GROSS_TRACTION_RATIO",
            TestFn::SlipForTraction => "TF_SLIP_FOR_TRACTION",
            TestFn::MotionResistanceRatio => "TF_MOTION_RESISTANCE_RATIO",
            TestFn::WheelSpeedForSlip => "TF_WHEEL_SPEED_FOR_SLIP",
            TestFn::TireLoads => "TF_TIRE_LOADS",
            TestFn::DragForce => "TF_DRAG_FORCE",
            TestFn::GridCell => "TF_GRID_CELL",
            TestFn::Bilinear => "TF_BILINEAR",
            TestFn::EnvelopeTorqueMax => "TF_ENVELOPE_TORQUE_MAX",
            TestFn::ChainEfficiency => "TF_CHAIN_EFFICIENCY",
            TestFn::WheelTorque => "TF_WHEEL_TORQUE",
            TestFn::GearForSpeed => "TF_GEAR_FOR_SPEED",
            TestFn::MotorSpeedRpm => "TF_MOTOR_SPEED_RPM",
            TestFn::PreviewAcceleration => "TF_PREVIEW_ACCELERATION",
            TestFn::IntegrateError => "TF_INTEGRATE_ERROR",
            TestFn::Throttle => "TF_THROTTLE",
            TestFn::AxleSlip => "TF_AXLE_SLIP",
            TestFn::GroupSlip => "TF_GROUP_SLIP",
            TestFn::KahanAdd => "TF_KAHAN_ADD",
            TestFn::Signum => "TF_SIGNUM",
            TestFn::SlipForTractionAmplitude => "TF_SLIP_FOR_TRACTION_AMPLITUDE",
            TestFn::TireLoadsSinCos => "TF_TIRE_LOADS_SIN_COS",
            TestFn::BatteryPower => "TF_BATTERY_POWER",
            TestFn::MechanicalEfficiencyAt => "TF_MECHANICAL_EFFICIENCY_AT",
            TestFn::WheelLoads => "TF_WHEEL_LOADS",
            TestFn::UnitLimit => "TF_UNIT_LIMIT",
            TestFn::Driver => "TF_DRIVER",
            TestFn::Tires => "TF_TIRES",
            TestFn::Vehicle => "TF_VEHICLE",
            TestFn::SlipControl => "TF_SLIP_CONTROL",
            TestFn::MagicFormulaRatio => "TF_MAGIC_FORMULA_RATIO",
            TestFn::MagicFormulaSlip => "TF_MAGIC_FORMULA_SLIP",
            TestFn::LugreRatio => "TF_LUGRE_RATIO",
            TestFn::LugrePeak => "TF_LUGRE_PEAK",
            TestFn::LugreSlip => "TF_LUGRE_SLIP",
            TestFn::ShepherdOcv => "TF_SHEPHERD_OCV",
            TestFn::BatteryCurrentForPower => "TF_BATTERY_CURRENT_FOR_POWER",
            TestFn::SocStep => "TF_SOC_STEP",
            TestFn::EngineTorqueStep => "TF_ENGINE_TORQUE_STEP",
            TestFn::FuelMassFlow => "TF_FUEL_MASS_FLOW",
            TestFn::SupervisorMode => "TF_SUPERVISOR_MODE",
            TestFn::SupervisorGeneratorPower => "TF_SUPERVISOR_GENERATOR_POWER",
            TestFn::AmtGear => "TF_AMT_GEAR",
            TestFn::StageOutputTorque => "TF_STAGE_OUTPUT_TORQUE",
            TestFn::StageInputTorque => "TF_STAGE_INPUT_TORQUE",
            TestFn::Couple => "TF_COUPLE",
            TestFn::CvtChoose => "TF_CVT_CHOOSE",
            TestFn::SingleSplit => "TF_SINGLE_SPLIT",
            TestFn::GeneratorShaftTorqueMax => "TF_GENERATOR_SHAFT_TORQUE_MAX",
            TestFn::GeneratorElectricPower => "TF_GENERATOR_ELECTRIC_POWER",
            TestFn::MachineEta => "TF_MACHINE_ETA",
            TestFn::GeneratorElectric => "TF_GENERATOR_ELECTRIC",
            TestFn::MotorTorqueForWheel => "TF_MOTOR_TORQUE_FOR_WHEEL",
            TestFn::EngineTorqueMax => "TF_ENGINE_TORQUE_MAX",
            TestFn::EngineEfficiency => "TF_ENGINE_EFFICIENCY",
            TestFn::FuelAtPoint => "TF_FUEL_AT_POINT",
            TestFn::BestOperatingPointWithin => "TF_BEST_OPERATING_POINT_WITHIN",
            TestFn::TireGains => "TF_TIRE_GAINS",
            TestFn::NextGroupSpeed => "TF_NEXT_GROUP_SPEED",
            TestFn::SlipPerN => "TF_SLIP_PER_N",
        }
    }
}

/// The test entry point of `shaders/test_functions.wgsl` compiled with the
/// kernel's functions (for the per-function WGSL-versus-Rust tests), with a
/// buffer of drivetrains the stage tests index.
#[doc(hidden)]
pub struct TestKernel {
    pipeline: wgpu::ComputePipeline,
    globals: wgpu::Buffer,
    maps_view: wgpu::TextureView,
    drivetrains: wgpu::Buffer,
}

/// Inputs and outputs per test case.
/// Steps per dispatch for lanes with an iterative tire inverse (see `run_batch`).
pub const ITERATIVE_TIRE_STEPS_PER_DISPATCH: u32 = 500;
/// Steps per dispatch for hybrid lanes: each step loops over the engine map's
/// speeds (101), the CVT's ratios (32) and maybe a tire inverse, within
/// llvmpipe's 65,535 iterations per invocation.
pub const HYBRID_STEPS_PER_DISPATCH: u32 = 250;

pub const TEST_INPUTS: usize = 16;
pub const TEST_OUTPUTS: usize = 8;

impl GpuContext {
    #[doc(hidden)]
    pub fn test_kernel(
        &self,
        lib: &Library,
        vehicle: &Vehicle,
        sim: &SimParams,
        drivetrains: &[crate::model::drivetrain::Drivetrain],
    ) -> Result<TestKernel> {
        let (globals, maps_view) = constants(self, lib, vehicle, sim)?;
        let source = format!("{}\n{}", super::LANE_WGSL, super::TEST_FUNCTIONS_WGSL);
        let module = self
            .device
            .create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("test_functions"),
                source: wgpu::ShaderSource::Wgsl(source.into()),
            });
        let pipeline = self
            .device
            .create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("test_main"),
                layout: None,
                module: &module,
                entry_point: Some("test_main"),
                compilation_options: Default::default(),
                cache: None,
            });
        let mut blocks: Vec<GpuDrivetrain> = drivetrains.iter().map(GpuDrivetrain::new).collect();
        if blocks.is_empty() {
            blocks.push(bytemuck::Zeroable::zeroed());
        }
        let drivetrains = self.upload(
            "test_drivetrains",
            bytemuck::cast_slice(&blocks),
            wgpu::BufferUsages::STORAGE,
        );
        self.check_errors("building the test kernel")?;
        Ok(TestKernel {
            pipeline,
            globals,
            maps_view,
            drivetrains,
        })
    }
}

impl TestKernel {
    /// Runs test function `function` on every case; outputs in case order.
    pub fn run(
        &self,
        ctx: &GpuContext,
        function: TestFn,
        cases: &[[f32; TEST_INPUTS]],
    ) -> Result<Vec<[f32; TEST_OUTPUTS]>> {
        use wgpu::BufferUsages as U;
        let n = cases.len() as u32;
        let uniform = ctx.upload(
            "test_case",
            bytemuck::cast_slice(&[function as u32, n, 0, 0]),
            U::UNIFORM,
        );
        let input = ctx.upload("test_in", bytemuck::cast_slice(cases), U::STORAGE);
        let out_bytes = (cases.len() * TEST_OUTPUTS * 4) as u64;
        let output = buffer(&ctx.device, "test_out", out_bytes, U::STORAGE | U::COPY_SRC);
        let staging = buffer(
            &ctx.device,
            "test_staging",
            out_bytes,
            U::MAP_READ | U::COPY_DST,
        );
        let layout = self.pipeline.get_bind_group_layout(0);
        let bind_group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("test"),
            layout: &layout,
            entries: &[
                entry(0, &self.globals),
                wgpu::BindGroupEntry {
                    binding: 6,
                    resource: wgpu::BindingResource::TextureView(&self.maps_view),
                },
                entry(16, &uniform),
                entry(17, &input),
                entry(18, &output),
                entry(19, &self.drivetrains),
            ],
        });
        let mut enc = ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("test"),
            });
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("test_main"),
                timestamp_writes: None,
            });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind_group, &[]);
            pass.dispatch_workgroups(n.div_ceil(64), 1, 1);
        }
        enc.copy_buffer_to_buffer(&output, 0, &staging, 0, out_bytes);
        ctx.queue.submit(Some(enc.finish()));
        let bytes = ctx.read_back(&staging, out_bytes)?;
        let out: &[f32] = bytemuck::cast_slice(&bytes);
        Ok(out
            .chunks_exact(TEST_OUTPUTS)
            .map(|c| c.try_into().expect("chunks of TEST_OUTPUTS"))
            .collect())
    }
}
