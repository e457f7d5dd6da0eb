use anyhow::Context;
use clap::Subcommand;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use tractor_sweep::maps::{self, generate, plot, validate, EffMap, Library};

#[derive(Subcommand)]
pub enum MapsCmd {
    /// Generate the project's maps from the loss models (writes maps/).
    Generate {
        /// Output folder.
        #[arg(long, default_value = "maps")]
        out: PathBuf,
    },
    /// Print each map's figures and its validation against the published maps.
    Info {
        /// Read the maps from this folder instead of the compiled-in ones.
        #[arg(long)]
        dir: Option<PathBuf>,
        /// Read the published reference maps from this folder (the same file
        /// names as maps/reference/, e.g. the full grids) instead of the
        /// compiled-in samples.
        #[arg(long)]
        reference: Option<PathBuf>,
    },
    /// Print the diesel engine map's figures and its peak BSFC.
    Engine {
        /// Read the engine map from this folder instead of the compiled-in one.
        #[arg(long)]
        dir: Option<PathBuf>,
    },
    /// Draw one map as an SVG heat image with contours, envelope and legend.
    Plot {
        /// Map name (e.g. psm_motor) or path to a map's .csv (not with --candidate).
        #[arg(required_unless_present = "candidate", conflicts_with = "candidate")]
        map: Option<String>,
        /// Output file (default: <name>.svg, or candidate-<N>-<cycle>.svg).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Instead: the accumulated chain efficiency (inverter·motor·gearbox·fixed
        /// stages) of this design's unit, scaled to its size, with the load points
        /// of its lane on `--cycle` (the method paper's Fig. 9).
        #[arg(long, requires = "cycle")]
        candidate: Option<usize>,
        /// The cycle of the load points.
        #[arg(long)]
        cycle: Option<String>,
        /// Which drive unit of the design (0: front or the one motor).
        #[arg(long, default_value_t = 0)]
        unit: usize,
        #[command(flatten)]
        inputs: super::settings::InputArgs,
    },
}

/// `maps info`: every map's figures, each motor map against its published
/// reference (compiled in, or read from `reference`).
fn info_all(dir: Option<&Path>, reference: Option<&Path>) -> anyhow::Result<()> {
    let lib = match dir {
        Some(d) => Library::load_dir(d)?,
        None => Library::embedded()?,
    };
    let mut out = std::io::stdout().lock();
    for m in lib.iter() {
        info(&mut out, m)?;
        if m.meta.component == "motor" {
            let t = m.meta.machine;
            let r = match reference {
                Some(d) => validate::Reference::load(d, validate::reference_name(t)),
                None => validate::Reference::embedded(t),
            };
            match r {
                Ok(r) => print_validation(&mut out, &validate::validate(m, &r))?,
                Err(e) => writeln!(out, "  validation skipped: {e}")?,
            }
        }
    }
    Ok(())
}

pub fn run(cmd: MapsCmd) -> anyhow::Result<()> {
    match cmd {
        MapsCmd::Generate { out } => generate_all(&out)?,
        MapsCmd::Info { dir, reference } => info_all(dir.as_deref(), reference.as_deref())?,
        MapsCmd::Engine { dir } => engine_info(dir.as_deref())?,
        MapsCmd::Plot {
            candidate: Some(id),
            cycle,
            unit,
            out,
            inputs,
            ..
        } => {
            let cycle = cycle.expect("clap requires --cycle with --candidate");
            let (svg, name) = candidate_plot(&inputs, id, &cycle, unit)?;
            let out = out.unwrap_or_else(|| PathBuf::from(format!("{name}.svg")));
            tractor_sweep::io::write_atomic(&out, |w| w.write_all(svg.as_bytes()))?;
            println!("wrote {}", out.display());
        }
        MapsCmd::Plot { map, out, .. } => {
            let map = map.expect("clap requires a map without --candidate");
            plot_map(&map, out)?;
        }
    }
    Ok(())
}

/// `maps generate`: writes every map, then reads them back.
fn generate_all(out: &Path) -> anyhow::Result<()> {
    for m in generate::all_maps() {
        maps::write_map(&m, out)?;
        println!(
            "wrote {}",
            out.join(format!("{}.csv", m.meta.name)).display()
        );
    }
    let engine = maps::engine::project_engine_map();
    maps::engine::write_engine_map(&engine, out)?;
    println!(
        "wrote {}",
        out.join(format!("{}.csv", engine.meta.name)).display()
    );
    Library::load_dir(out).context("re-reading the generated maps")?;
    maps::engine::load_engine_map(&out.join(format!("{}.csv", engine.meta.name)))
        .context("re-reading the generated engine map")?;
    Ok(())
}

/// `maps engine`: the engine map's figures and its peak BSFC.
fn engine_info(dir: Option<&Path>) -> anyhow::Result<()> {
    let m = match dir {
        Some(d) => maps::engine::load_engine_map(
            &d.join(format!("{}.csv", maps::engine::ENGINE_MAP_NAME)),
        )?,
        None => maps::engine::embedded_engine_map()?,
    };
    let (e, n, t) = m.peak();
    let md = &m.meta;
    println!(
        "{}: engine, P_rated {:.1} kW at {:.0} rpm, T_max {:.1} N·m, idle {:.0} rpm, grid {}×{} (Δn {} rpm, ΔT {} N·m); \
         peak η {:.4} at {:.0} rpm, {:.1} N·m ({:.1} kW): BSFC {:.1} g/kWh (H_u {} MJ/kg)",
        md.name,
        md.reference_power_kw,
        md.rated_speed_rpm,
        md.max_torque_nm,
        md.idle_speed_rpm,
        m.grid.n_speed,
        m.grid.n_torque,
        m.grid.speed_step_rpm,
        m.grid.torque_step_nm,
        e,
        n,
        t,
        t * n * std::f64::consts::PI / 30.0 / 1e3,
        maps::engine::bsfc_g_per_kwh(e, md.fuel_lhv_mj_kg),
        md.fuel_lhv_mj_kg
    );
    Ok(())
}

/// `maps plot MAP`: one map (by name or .csv path) as SVG.
fn plot_map(map: &str, out: Option<PathBuf>) -> anyhow::Result<()> {
    let m = if map.ends_with(".csv") {
        maps::load_map(std::path::Path::new(map))?
    } else {
        Library::embedded()?.get(map).cloned().with_context(|| {
            format!("no map named '{map}' (try psm_motor, im_gearbox_2, … or a .csv path)")
        })?
    };
    let out = out.unwrap_or_else(|| PathBuf::from(format!("{}.svg", m.meta.name)));
    let text = plot::svg(&m);
    tractor_sweep::io::write_atomic(&out, |w| w.write_all(text.as_bytes()))?;
    println!("wrote {}", out.display());
    Ok(())
}

/// The chain map of a design's unit scaled to its size, and its lane's load points.
fn candidate_plot(
    inputs: &super::settings::InputArgs,
    id: usize,
    cycle: &str,
    unit: usize,
) -> anyhow::Result<(String, String)> {
    use tractor_sweep::model::drivetrain::GearboxMap;
    use tractor_sweep::model::lane::{simulate, Trace};
    let inputs = inputs.load()?;
    let n = inputs.candidates.len();
    let Some(&cand) = inputs.candidates.get(id) else {
        anyhow::bail!("--candidate: value '{id}': the design space has candidates 0..{n}");
    };
    let prepared = inputs.prepare();
    let Some(yi) = prepared.cycles.iter().position(|c| c.name == cycle) else {
        let names: Vec<&str> = prepared.cycles.iter().map(|c| c.name.as_str()).collect();
        anyhow::bail!(
            "--cycle: value '{cycle}': no such cycle (have {})",
            names.join(", ")
        );
    };
    let cands = [cand];
    let job = inputs.job(&cands, &prepared);
    let train = cand.drivetrain(job.lib, &job.vehicle);
    if unit >= train.n_units {
        anyhow::bail!(
            "--unit: value '{unit}': candidate {id} has {} drive unit(s)",
            train.n_units
        );
    }
    let u = &train.units[unit];
    let maps = job.lib.machine(u.machine);
    // η_inverter·η_motor·η_gearbox·η_fixed per grid point, torque scaled by k.
    let mut m: EffMap = maps.motor.clone();
    for (k, e) in m.eta.iter_mut().enumerate() {
        let gear = match u.gearbox {
            GearboxMap::SingleSpeed => maps.gearbox[0].eta[k],
            GearboxMap::TwoSpeed => maps.gearbox[1].eta[k],
            GearboxMap::Constant => 1.0,
        };
        *e *= maps.inverter.eta[k] * gear * u.eta_fixed;
    }
    m.grid.torque_step_nm *= u.k;
    for t in &mut m.torque_max_nm {
        *t *= u.k;
    }
    m.meta.max_torque_nm *= u.k;
    m.meta.reference_power_kw *= u.k;
    m.meta.component = "chain (inverter·motor·gearbox·fixed)".into();
    m.meta.name = format!("candidate {id} unit {unit}");
    let every = ((0.5 / job.sim.dt_s).round() as usize).max(1);
    let mut trace = Trace::new(every);
    simulate(
        &train,
        &job.cycles[yi],
        &job.vehicle,
        job.lib,
        &job.sim,
        &mut trace,
    );
    let points: Vec<plot::LoadPoint> = trace
        .rows
        .iter()
        .map(|r| plot::LoadPoint {
            speed_rpm: r.motor_speed_rpm[unit].abs(),
            torque_nm: r.motor_torque_nm[unit].abs(),
            generating: r.motor_torque_nm[unit] < 0.0,
        })
        .collect();
    let label = format!("{} on {cycle}, every 0.5 s", cand.describe());
    Ok((
        plot::svg_with_points(&m, &points, &label),
        format!("candidate-{id}-{cycle}"),
    ))
}

fn info(out: &mut impl std::io::Write, m: &EffMap) -> std::io::Result<()> {
    let (e, n, t) = validate::peak(m);
    let md = &m.meta;
    writeln!(
        out,
        "{}: {} {}{}, P_ref {:.1} kW, base {:.0} rpm, n_max {:.0} rpm, T_max {:.1} N·m, grid {}×{} (Δn {} rpm, ΔT {} N·m); peak η {:.4} at {:.0} rpm, {:.1} N·m",
        md.name,
        md.machine,
        md.component,
        if md.gears > 0 { format!(" ({} gear{})", md.gears, if md.gears > 1 { "s" } else { "" }) } else { String::new() },
        md.reference_power_kw,
        md.base_speed_rpm,
        md.max_speed_rpm,
        md.max_torque_nm,
        m.grid.n_speed,
        m.grid.n_torque,
        m.grid.speed_step_rpm,
        m.grid.torque_step_nm,
        e,
        n,
        t
    )
}

fn print_validation(
    out: &mut impl std::io::Write,
    v: &validate::Validation,
) -> std::io::Result<()> {
    writeln!(
        out,
        "  vs {} (torque scaled by k = {:.4}): peak {:.4} at ({:.0} rpm, {:.1} N·m) vs ours {:.4} ({:+.2} points); \
         mean |Δη| {:.2} points (max {:.2}) over {} common points; near-peak (≥ peak − 1 point) regions {} ref / {} ours, IoU {:.3}",
        v.reference,
        v.k,
        v.peak_ref.0,
        v.peak_ref.1,
        v.peak_ref.2,
        v.peak_ours.0,
        (v.peak_ours.0 - v.peak_ref.0) * 100.0,
        v.mean_abs_diff * 100.0,
        v.max_abs_diff * 100.0,
        v.n_common,
        v.n_near_ref,
        v.n_near_ours,
        v.iou
    )
}
