//! One lane's step loop on the CPU (set-up outside the timed closure): a
//! mid-size two-gear design of each topology over the seed-drill cycle, the
//! shortest reference operation. Throughput is reported in lane-steps.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use tractor_sweep::model::lane::{simulate, Lane};
use tractor_sweep::space::Topology;
use tractor_sweep::sweep::{Inputs, Sources};

fn lane_step_loop(c: &mut Criterion) {
    let inputs = Inputs::load(&Sources::default()).expect("embedded inputs");
    let prepared = inputs.prepare();
    let cycle = prepared
        .cycles
        .iter()
        .position(|y| y.name == "seed_drill")
        .unwrap_or(0);
    let mut group = c.benchmark_group("lane");
    for topo in [Topology::AxleIndividual, Topology::CentralMotor] {
        let cand = *inputs
            .candidates
            .iter()
            .filter(|k| k.topology == topo && k.gears == 2)
            .nth(inputs.candidates.len() / 8)
            .or_else(|| inputs.candidates.iter().find(|k| k.topology == topo))
            .expect("a candidate of the topology");
        let job = inputs.job(std::slice::from_ref(&cand), &prepared);
        let lane = Lane::new(&cand, job.lib, &job.vehicle);
        let steps = simulate(&lane, &job.cycles[cycle], &job.vehicle, &job.sim, &mut ()).time_s
            / job.sim.dt_s;
        group.throughput(Throughput::Elements(steps.round() as u64));
        group.sample_size(10);
        group.bench_function(format!("{}_{}", topo, job.cycles[cycle].name), |b| {
            b.iter(|| {
                black_box(simulate(
                    &lane,
                    &job.cycles[cycle],
                    &job.vehicle,
                    &job.sim,
                    &mut (),
                ))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, lane_step_loop);
criterion_main!(benches);
