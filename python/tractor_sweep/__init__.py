"""tractor-sweep from Python: the design space, the full sweep, any batch of
designs and one design's trace, run by the same library as the command line
(CPU reference or GPU, ``backend="auto"|"cpu"|"gpu"``).

Tables come back as pyarrow Tables (``to="pandas"`` for a DataFrame) with the
columns of the command line's CSV files (README.md, "Output"). Refused inputs
raise :class:`TractorSweepError` with the command line's message.

Every function takes the inputs the command line does: ``config`` (a TOML
file), ``cycles`` (cycle CSV files, their TOML sidecars beside them),
``maps`` (a folder of machine maps), ``dt_s``, ``tire_model``
(``"brixius"``, ``"magic_formula"``, ``"lugre"``) and ``slip_control``; left
out, the embedded defaults.
"""

from . import _native
from ._arrow import table as _table

TractorSweepError = _native.TractorSweepError
__version__ = _native.VERSION

__all__ = ["Study", "space", "sweep", "evaluate", "simulate", "TractorSweepError", "DESIGN_VARIABLES"]

#: The columns of a design (``evaluate``, ``simulate``); missing powers are 0,
#: a missing ``gear_step`` is 1, ``gears`` 1, ``machine_rear`` the front's.
DESIGN_VARIABLES = tuple(_native.DESIGN_VARIABLES)


def _inputs(config, cycles, maps, dt_s, tire_model, slip_control):
    if isinstance(cycles, (str, bytes)) or hasattr(cycles, "__fspath__"):
        cycles = [cycles]
    return {
        "config": None if config is None else str(config),
        "cycles": None if cycles is None else [str(c) for c in cycles],
        "maps": None if maps is None else str(maps),
        "dt_s": dt_s,
        "tire_model": tire_model,
        "slip_control": slip_control,
    }


def _out(columns, to):
    t = _table(columns)
    if to == "arrow":
        return t
    if to == "pandas":
        return t.to_pandas()
    raise ValueError(f"to: value {to!r}: must be 'arrow' or 'pandas'")


def _records(designs):
    """Designs as a list of dicts: a pyarrow Table, a pandas DataFrame, a
    dict of columns, a list of dicts or one dict."""
    if hasattr(designs, "to_pylist"):  # pyarrow Table / RecordBatch
        return designs.to_pylist()
    if hasattr(designs, "to_dict") and hasattr(designs, "columns"):  # DataFrame
        return designs.to_dict("records")
    if isinstance(designs, dict):
        values = list(designs.values())
        if values and all(isinstance(v, (list, tuple)) or hasattr(v, "tolist") for v in values):
            cols = {k: (v.tolist() if hasattr(v, "tolist") else list(v)) for k, v in designs.items()}
            n = {len(v) for v in cols.values()}
            if len(n) != 1:
                raise TractorSweepError(f"designs: columns of different lengths {sorted(n)}")
            return [dict(zip(cols, row)) for row in zip(*cols.values())]
        return [designs]
    return [dict(d) for d in designs]


class Study:
    """The inputs of a config, loaded and checked once; ``space``, ``sweep``,
    ``evaluate`` and ``simulate`` as methods (an optimiser's loop loads
    nothing again). The arguments are the command line's input flags."""

    def __init__(self, config=None, cycles=None, *, maps=None, dt_s=None,
                 tire_model=None, slip_control=False):
        self._s = _native.Study(_inputs(config, cycles, maps, dt_s, tire_model, slip_control))

    @property
    def cycles(self):
        """The cycles' names, in the order of the per-cycle columns."""
        return self._s.cycles()

    def __len__(self):
        return self._s.size()

    def __repr__(self):
        return f"<tractor_sweep.Study: {len(self)} candidates, cycles {', '.join(self.cycles)}>"

    def space(self, to="arrow"):
        """The design space: ``candidate_id`` and the design variables."""
        return _out(_native.space(self._s), to)

    def sweep(self, backend="auto", progress=True, *, adapter=None, to="arrow"):
        """Every candidate over every cycle: the rows of sweep.csv
        (feasibility, mix, Pareto rank and crowding, per-cycle figures), in
        memory. ``progress`` draws a bar and the run's notes on stderr."""
        return _out(_native.sweep(self._s, backend, adapter, bool(progress)), to)

    def evaluate(self, designs, backend="auto", *, adapter=None, progress=False, to="arrow"):
        """A batch of designs of your choosing (a pyarrow Table, a DataFrame,
        a dict of columns or a list of dicts of ``DESIGN_VARIABLES``; rows of
        a sweep or an evaluation pass as they are, their results ignored) run as
        lanes on the backend: their sweep.csv columns in the order given, with
        ``design`` (the batch row) first; ``candidate_id`` is the design-space
        id where a design is one of the config's candidates, else null.
        Pareto rank and crowding are among the batch. A refused design is
        named by its row ("candidate 3: …"). The backend ``auto`` (or
        ``adapter``) picks on a Study's first evaluate is kept for its next
        ones, so a loop probes the adapters once."""
        rows = _records(designs)
        return _out(_native.evaluate(self._s, rows, backend, adapter, bool(progress)), to)

    def simulate(self, design, cycle="tillage", *, every_s=0.1, with_figures=False, to="arrow"):
        """One design on one cycle on the CPU reference: its trace (a row every
        ``every_s`` seconds, the columns of ``simulate --trace``, unrounded).
        With ``with_figures``, also the lane's figures (the sweep.csv columns
        of that cycle, without its prefix, and ``candidate_id``) as a dict."""
        (row,) = [design] if isinstance(design, dict) else _records(design)
        columns, figures = _native.simulate(self._s, dict(row), cycle, float(every_s))
        trace = _out(columns, to)
        return (trace, figures) if with_figures else trace


def space(config=None, *, cycles=None, maps=None, to="arrow"):
    """The config's design space: ``candidate_id`` and the design variables."""
    return Study(config, cycles, maps=maps).space(to=to)


def sweep(config=None, cycles=None, backend="auto", progress=True, *, maps=None,
          dt_s=None, tire_model=None, slip_control=False, adapter=None, to="arrow"):
    """``Study(...).sweep(...)``: the whole sweep of a config in memory."""
    study = Study(config, cycles, maps=maps, dt_s=dt_s, tire_model=tire_model,
                  slip_control=slip_control)
    return study.sweep(backend, progress, adapter=adapter, to=to)


def evaluate(designs, cycles=None, backend="auto", *, config=None, maps=None,
             dt_s=None, tire_model=None, slip_control=False, adapter=None,
             progress=False, to="arrow"):
    """``Study(...).evaluate(designs, ...)``: a batch of designs as lanes."""
    study = Study(config, cycles, maps=maps, dt_s=dt_s, tire_model=tire_model,
                  slip_control=slip_control)
    return study.evaluate(designs, backend, adapter=adapter, progress=progress, to=to)


def simulate(design, cycle="tillage", *, config=None, cycles=None, maps=None,
             dt_s=None, tire_model=None, slip_control=False, every_s=0.1,
             with_figures=False, to="arrow"):
    """``Study(...).simulate(design, cycle, ...)``: one design's trace."""
    study = Study(config, cycles, maps=maps, dt_s=dt_s, tire_model=tire_model,
                  slip_control=slip_control)
    return study.simulate(design, cycle, every_s=every_s, with_figures=with_figures, to=to)
