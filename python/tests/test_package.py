"""The Python package against the command line: the same tables, traces and
messages, in memory."""

import math

import pyarrow as pa
import pytest

import tractor_sweep as ts
from conftest import cli, gpu_required


def same(csv_field, value, kind):
    """A CSV field of the CLI and the package's typed value are the same."""
    if csv_field == "":
        return value is None or value == ""
    if kind == pa.bool_():
        return value == (csv_field == "true")
    if kind == pa.int64():
        return value == int(csv_field)
    if kind == pa.float64():
        x = float(csv_field)
        return (math.isnan(x) and math.isnan(value)) or x == value
    return value == csv_field


@pytest.fixture(scope="module")
def study(small):
    return ts.Study(small)


def test_the_sweep_in_memory_is_sweep_csv_exactly(study, cli_sweep):
    _, header, rows = cli_sweep
    t = study.sweep(backend="cpu", progress=False)
    assert t.column_names == header
    assert t.num_rows == len(rows) == len(study) == 72
    assert t.schema.field("feasible").type == pa.bool_()
    assert t.schema.field("pareto_rank").type == pa.int64()
    for name in header:
        kind = t.schema.field(name).type
        got = t.column(name).to_pylist()
        bad = [i for i, r in enumerate(rows) if not same(r[name], got[i], kind)]
        assert not bad, f"{name}: rows {bad[:5]} differ: {rows[bad[0]][name]!r} vs {got[bad[0]]!r}"
    assert sum(t.column("feasible").to_pylist()) > 0


def test_the_space_lists_the_candidates_with_their_design_variables(study, cli_sweep):
    _, _, rows = cli_sweep
    s = study.space()
    assert s.column_names == ["candidate_id", *ts.DESIGN_VARIABLES]
    assert s.column("candidate_id").to_pylist() == list(range(72))
    for name in ("topology", "gears", "power_rear_kw", "gear_step"):
        kind = s.schema.field(name).type
        assert all(same(r[name], v, kind) for r, v in zip(rows, s.column(name).to_pylist())), name


def test_evaluate_gives_the_sweep_rows_of_the_same_designs(study, cli_sweep):
    _, header, rows = cli_sweep
    ids = [0, 5, 17, 40, 41, 71]
    designs = study.space().take(ids)
    e = study.evaluate(designs, backend="cpu")
    assert e.column_names == ["design", *header]
    assert e.column("design").to_pylist() == list(range(len(ids)))
    assert e.column("candidate_id").to_pylist() == ids
    batch_relative = {"candidate_id", "pareto_rank", "crowding"}
    for name in header:
        if name in batch_relative:
            continue
        kind = e.schema.field(name).type
        got = e.column(name).to_pylist()
        for k, i in enumerate(ids):
            assert same(rows[i][name], got[k], kind), (name, i, rows[i][name], got[k])


def test_designs_come_in_any_table_form_and_off_the_grid(study):
    d = {"topology": ["axle_individual", "central_motor"], "machine_front": ["im", "psm"],
         "gears": [2, 2], "power_front_kw": [60.0, 0.0], "power_rear_kw": [85.0, 0.0],
         "power_central_kw": [0.0, 145.0], "gear_step": [1.6, 1.55]}
    a = study.evaluate(d, backend="cpu")
    b = study.evaluate(pa.table(d), backend="cpu")
    c = study.evaluate(pa.table(d).to_pandas(), backend="cpu", to="pandas")
    assert a.equals(b)
    assert list(c["mix_energy_kwh_per_h"]) == a.column("mix_energy_kwh_per_h").to_pylist()
    assert a.column("candidate_id").to_pylist() == [None, None]  # not grid points
    assert a.column("machine_rear").to_pylist() == ["im", "psm"]  # rear follows the front
    assert all(e > 0 for e in a.column("mix_energy_kwh_per_h").to_pylist())


def test_refusals_are_python_exceptions_with_the_cli_message(study, tmp_path):
    with pytest.raises(ts.TractorSweepError, match=r"candidate 1: power_rear_kw: value '0'"):
        study.evaluate([{"topology": "central_motor", "power_central_kw": 100.0},
                        {"topology": "axle_individual", "power_front_kw": 50.0}])
    with pytest.raises(ts.TractorSweepError, match=r"designs: column 'power_frnt_kw'"):
        study.evaluate([{"topology": "axle_individual", "power_frnt_kw": 50.0}])
    with pytest.raises(ts.TractorSweepError, match=r"topology: value 'axle'.*axle_individual"):
        study.evaluate([{"topology": "axle"}])
    with pytest.raises(ts.TractorSweepError, match=r"backend: value 'tpu'"):
        study.evaluate([{"topology": "central_motor", "power_central_kw": 100.0}], backend="tpu")
    bad = tmp_path / "bad.toml"
    bad.write_text("[space]\nai_rear_kww = 3\n")
    with pytest.raises(ts.TractorSweepError) as e:
        ts.Study(bad)
    p = cli("sweep", "--config", bad, "--out", tmp_path / "o", check=False)
    assert p.returncode != 0
    assert p.stderr.strip().splitlines()[-1] == f"error: {e.value}"
    assert "did you mean `ai_rear_kw`" in str(e.value)


def test_simulate_gives_the_cli_trace_unrounded_and_the_sweep_figures(study, small, cli_sweep, tmp_path):
    import csv

    _, _, rows = cli_sweep
    cid = 41
    design = study.space().take([cid]).to_pylist()[0]
    trace, fig = study.simulate(design, "transport", every_s=0.5, with_figures=True)
    path = tmp_path / "t.csv"
    cli("simulate", "--config", small, "--id", cid, "--cycle", "transport",
        "--every-s", "0.5", "--trace", path)
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        lines = list(reader)
    assert trace.column_names == header and trace.num_rows == len(lines)
    for k, name in enumerate(header):
        got = trace.column(name).to_pylist()
        for line, v in zip(lines, got):
            field = line[k]
            if "." in field:  # rounded to the field's decimals
                d = len(field.split(".")[1])
                assert abs(float(field) - v) <= 0.5 * 10 ** -d + 1e-12, (name, field, v)
            else:
                assert str(v) == field, (name, field, v)
    assert fig["candidate_id"] == cid
    for name, v in fig.items():
        if name != "candidate_id":
            field = rows[cid][f"transport_{name}"]
            assert (field == "" and v is None) or same(field, v, pa.bool_() if isinstance(v, bool)
                                                       else pa.int64() if isinstance(v, int)
                                                       else pa.float64()), name
    with pytest.raises(ts.TractorSweepError, match=r"cycle: value 'ploughing': no such cycle"):
        study.simulate(design, "ploughing")


def test_progress_goes_to_stderr(study, capfd):
    study.evaluate([{"topology": "central_motor", "power_central_kw": 120.0}], backend="cpu",
                   progress=True)
    err = capfd.readouterr().err
    assert err.splitlines()[-1] == "100 % of 5 lanes", err  # a log: a line per 10 %


def test_the_gpu_backend_agrees_with_the_cpu_reference(study):
    designs = study.space().take([3, 20, 45, 60])
    try:
        g = study.evaluate(designs, backend="gpu")
    except ts.TractorSweepError as e:
        if gpu_required():
            raise
        pytest.skip(f"no GPU adapter here: {e}")
    c = study.evaluate(designs, backend="cpu")
    for name in ("mix_energy_kwh_per_h", "tillage_energy_kwh", "transport_energy_kwh"):
        for x, y in zip(g.column(name).to_pylist(), c.column(name).to_pylist()):
            assert abs(x - y) <= 5e-3 * abs(y) + 1e-6, (name, x, y)  # check's per-lane tolerance


def test_a_study_keeps_the_backend_auto_chose(small, capfd):
    s = ts.Study(small)
    designs = s.space().take([2, 30])
    a = s.evaluate(designs, backend="auto", progress=True)
    first = capfd.readouterr().err
    b = s.evaluate(designs, backend="auto", progress=True)
    second = capfd.readouterr().err
    assert a.equals(b)
    chose = [l for l in first.splitlines() if l.startswith("auto:")]
    if gpu_required():  # CI has lavapipe: auto says what it chose
        assert chose, first
    if chose:
        assert not [l for l in second.splitlines() if l.startswith("auto:")], second


def test_a_result_row_passes_as_a_design(study):
    rows = study.sweep(backend="cpu", progress=False).take([5, 17])
    a = study.evaluate(rows, backend="cpu")
    b = study.evaluate(study.space().take([5, 17]), backend="cpu")
    assert a.equals(b)
    assert study.evaluate(a, backend="cpu").equals(a)  # an evaluation's rows too
    trace = study.simulate(rows.slice(0, 1), "mowing")
    assert trace.num_rows > 0
