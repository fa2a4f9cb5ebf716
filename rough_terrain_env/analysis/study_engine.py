"""The chunked study engine: a maneuver metric over an N x k factor matrix and terrain seeds.

Each row of the matrix holds values of Table 4.1 factors (the table and how each factor moves
the robot's parameters are defined once, in the core's randomisation module);
each row also has a terrain seed. :func:`evaluate` cuts the rows into chunks, turns each chunk
into simulation cases and runs them through :func:`rough_terrain_env.maneuvers.run_batch`
(Rust, rayon over all cores, GIL released), and reduces every run to a few numbers
(:attr:`ManeuverModel.outputs`).

Properties:

* **Deterministic**: a case is a pure function of its row and seed, so the result is
  bit-identical whatever the chunk size, the thread count or the backend.
* **Nothing lost**: with ``out_dir``, every finished chunk is written at once (``.npz``, written
  to a temporary name, flushed and renamed, so no chunk is ever half-written), next to a
  ``manifest.json`` holding a SHA-256 hash of the inputs. A run interrupted at any point (an
  error, Ctrl-C, a killed process) resumes from the chunks on disk and ends with the same bits
  as an uninterrupted one. A chunk that cannot be used (empty, truncated, of another shape, or
  copied from another study or position: each chunk stores a key naming both) is run again
  and counted in :attr:`StudyOutputs.damaged`. A folder holding another study's chunks, or
  chunk files without a manifest, is refused; the engine never deletes a file (only
  :func:`remove_chunk_folder` does, and only the files of a folder it wrote).
* **Beyond one machine**: ``backend="ray"`` sends chunks to Ray tasks (a local instance unless
  ``ray_address`` names a cluster) and writes them as they come back; the local backend stays
  the default.

>>> model = ManeuverModel.braking(factors=("ground_friction",), terrain="flat")
>>> r = evaluate(model, [[0.8], [1.0]], progress=False)
>>> r.values.shape, r.outputs[0]
((2, 3), 'stopping_distance')
"""

from __future__ import annotations

import functools
import hashlib
import json
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from rough_terrain_env import _core, maneuvers
from rough_terrain_env.analysis._files import replace_atomically, write_text_atomically
from rough_terrain_env.params import Params

__all__ = [
    "StudyOutputs",
    "FactorInfo",
    "ManeuverModel",
    "evaluate",
    "factor_table",
    "is_chunk_folder",
    "nominal_path",
    "ray_runtime_env",
    "remove_chunk_folder",
    "resume_summary",
]

#: Format of the chunk folder; part of the hash, so a change of format never mixes chunks.
#: 2: every chunk stores a key naming its study and position.
FORMAT_VERSION = 2

#: Default rows per chunk: large enough to keep both cores busy through a chunk's tail, small
#: enough that an interruption loses little.
DEFAULT_CHUNK = 128


@dataclass(frozen=True)
class FactorInfo:
    """One row of Table 4.1 as the core defines it (``env::randomization::thesis_factors``)."""

    name: str
    symbol: str
    title: str
    description: str
    unit: str
    nominal: float
    lower: float
    upper: float
    lower_closed: bool
    kind: str
    paths: tuple[str, ...]

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies in the factor's physical domain."""
        above = value > self.lower or (self.lower_closed and value == self.lower)
        return bool(np.isfinite(value) and above and value < self.upper)


def factor_table(params: Params | None = None, roughness: float | None = None) -> list[FactorInfo]:
    """The eleven factors of Table 4.1 with their nominal values for ``params`` (default: the
    thesis's robot) and nominal terrain roughness ``roughness`` (default: the core's 2.5)."""
    p = params if params is not None else Params.defaults()
    d = _core.NOMINAL_ROUGHNESS if roughness is None else roughness
    rows = json.loads(_core.thesis_factors_json(p.to_json(), d))
    out = []
    for r in rows:
        upper = float("inf") if r["upper"] is None else float(r["upper"])
        out.append(FactorInfo(r["name"], r["symbol"], r["title"], r["description"], r["unit"],
                              float(r["nominal"]), float(r["lower"]), upper,
                              bool(r["lower_closed"]), r["kind"], tuple(r["paths"])))
    return out


def nominal_path(speed: float = 4.0, params: Params | None = None,
                 config: dict[str, Any] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The turn's nominal path (section 4.2.2): the command run by the nominal robot on flat
    ground; eq. 4.1 measures every other path against it."""
    cfg = {"speed": speed, **(config or {})}
    raw = _core.run_case_json(maneuvers.case("turning", cfg, params=params))
    return np.asarray(raw["path_x"]), np.asarray(raw["path_y"])


#: How D enters the study terrain's amplitude (an unstated assumption of the thesis): the
#: midpoint pass whose noise width does not change with D. Pass 1, the default, is eq. 2.3 as
#: written, with the study amplitude σ at the first pass: a rougher D adds roughness at every
#: finer scale. With pass p the terrain at the nominal D is the same, and a row's D tilts the
#: spectrum about the scale of pass p (σ·2^((p-1)(D_nominal - D)) at the first pass).
PIVOT_PASS = 1


@dataclass(frozen=True)
class ManeuverModel:
    """What one row of a study means: which maneuver, which factors the columns hold, the base
    parameters, the terrain. Picklable (for Ray) and hashable into the manifest.

    Build with :meth:`braking` or :meth:`turning`.

    Attributes:
        maneuver: ``"braking"`` or ``"turning"``.
        factors: Table 4.1 factor names of the matrix columns; the others stay nominal.
        params_json: Base parameter set (the core's JSON).
        roughness: Nominal fractal dimension D (used when ``terrain_roughness`` is not a column).
        config_json: Maneuver settings (``BrakingConfig`` / ``TurningConfig`` JSON).
        terrain: ``"fractal"`` (midpoint displacement with the row's D and seed) or ``"flat"``.
        terrain_json: Midpoint-displacement settings (iterations, size, amplitude, origin,
            and ``pivot_pass``: see :data:`PIVOT_PASS`).
        stiff: Near-rigid springs of section 4.3.2 (the closed-form check).
        nominal_x: Nominal path x for the turn's eq. 4.1 error.
        nominal_y: Nominal path y.
        effects_json: Effects switched by name (the core's ``Effects``; e.g. ``{"combined_slip":
            false}``), the sim-to-real knobs.
    """

    maneuver: Literal["braking", "turning"]
    factors: tuple[str, ...]
    params_json: str
    roughness: float
    config_json: str
    terrain: Literal["fractal", "flat"] = "fractal"
    terrain_json: str = "{}"
    stiff: bool = False
    nominal_x: tuple[float, ...] = ()
    nominal_y: tuple[float, ...] = ()
    effects_json: str = "{}"

    @classmethod
    def braking(cls, *, factors: Sequence[str] | None = None, params: Params | None = None,
                roughness: float | None = None, speed: float = 4.0,
                terrain: Literal["fractal", "flat"] = "fractal", stiff: bool = False,
                terrain_settings: dict[str, Any] | None = None,
                effects: Mapping[str, bool] | None = None,
                **config: Any) -> ManeuverModel:
        """Emergency braking from ``speed``; outputs stopping distance, stopped, strike.

        With ``stiff`` the integrator step defaults to the stiff configuration's 0.25 ms.
        """
        cfg = {"speed": speed, **config}
        if stiff:
            cfg.setdefault("dt", _core.STIFF_DT)
        return cls._make("braking", factors, params, roughness, cfg, terrain, stiff,
                         terrain_settings, effects)

    @classmethod
    def turning(cls, *, factors: Sequence[str] | None = None, params: Params | None = None,
                roughness: float | None = None, speed: float = 4.0,
                terrain: Literal["fractal", "flat"] = "fractal",
                terrain_settings: dict[str, Any] | None = None,
                effects: Mapping[str, bool] | None = None,
                **config: Any) -> ManeuverModel:
        """Constant-speed turn at ``speed``; outputs eq. 4.1 path error (against the nominal
        robot's path on flat ground), rollover, heading change, largest roll."""
        cfg = {"speed": speed, **config}
        nx, ny = nominal_path(speed, params, {k: v for k, v in cfg.items() if k != "speed"})
        m = cls._make("turning", factors, params, roughness, cfg, terrain, False,
                      terrain_settings, effects)
        return cls(**{**m.__dict__, "nominal_x": tuple(map(float, nx)),
                      "nominal_y": tuple(map(float, ny))})

    @classmethod
    def _make(cls, maneuver: Literal["braking", "turning"], factors: Sequence[str] | None,
              params: Params | None, roughness: float | None, cfg: dict[str, Any],
              terrain: Literal["fractal", "flat"], stiff: bool,
              terrain_settings: dict[str, Any] | None,
              effects: Mapping[str, bool] | None = None) -> ManeuverModel:
        p = params if params is not None else Params.defaults()
        nominal = {f.name: f.nominal for f in factor_table(p)}
        table = list(nominal)
        names = tuple(table if factors is None else factors)
        unknown = [n for n in names if n not in table]
        if unknown:
            raise ValueError(f"unknown factor(s) {unknown}; expected some of {table}")
        if len(set(names)) != len(names):
            raise ValueError(f"factors repeat a name: {list(names)}")
        if terrain not in ("fractal", "flat"):
            raise ValueError(f"terrain must be `fractal` or `flat`, got {terrain!r}")
        settings = {"iterations": maneuvers.STUDY_TERRAIN_ITERATIONS,
                    "size": maneuvers.STUDY_TERRAIN_SIZE,
                    "amplitude": maneuvers.STUDY_TERRAIN_AMPLITUDE,
                    "origin": [-1.0, -maneuvers.STUDY_TERRAIN_SIZE / 2]}
        settings.update(terrain_settings or {})
        model = cls(maneuver, names, p.to_json(),
                    float(_core.NOMINAL_ROUGHNESS if roughness is None else roughness),
                    json.dumps(cfg, sort_keys=True), terrain,
                    json.dumps(settings, sort_keys=True), stiff,
                    effects_json=json.dumps(dict(effects or {}), sort_keys=True))
        # Bad settings (an unknown effect, a config key, a terrain field) fail here, not per run.
        _core.check_case_json(model.cases([[nominal[n] for n in names]], [0])[0])
        return model

    @property
    def outputs(self) -> tuple[str, ...]:
        """Names of the columns of :attr:`StudyOutputs.values` (the first is the metric)."""
        if self.maneuver == "braking":
            return ("stopping_distance", "stopped", "chassis_strike")
        return ("path_error", "rollover", "heading_change", "max_roll")

    def fingerprint(self) -> str:
        """Stable text of every setting (for the manifest hash)."""
        return json.dumps(self.__dict__, sort_keys=True)

    def cases(self, rows: npt.ArrayLike, seeds: Sequence[int]) -> list[str]:
        """Simulation cases (JSON text) for factor rows and terrain seeds."""
        x = np.ascontiguousarray(np.asarray(rows, dtype=np.float64).reshape(-1, len(self.factors)))
        applied = _core.apply_factors_json(self.params_json, self.roughness, list(self.factors),
                                           x, self.stiff)
        settings = json.loads(self.terrain_json)
        pivot = int(settings.pop("pivot_pass", PIVOT_PASS))
        manoeuvre = json.dumps({"maneuver": self.maneuver, "config": json.loads(self.config_json)})
        out = []
        for (params_json, d), seed in zip(applied, seeds, strict=True):
            if self.terrain == "flat":
                terrain = '{"kind":"flat"}'
            else:
                # The noise of pass `pivot` is the nominal roughness's whatever the row's D.
                scale = 2.0 ** ((pivot - 1) * (self.roughness - d))
                row = {**settings, "amplitude": settings["amplitude"] * scale}
                terrain = json.dumps(maneuvers.fractal(d, int(seed), **row))
            out.append(f'{{"params":{params_json},"effects":{self.effects_json},'
                       f'"terrain":{terrain},"maneuver":{manoeuvre}}}')
        return out

    def metrics(self, results: Sequence[Any]) -> tuple[np.ndarray, list[str]]:
        """Output rows and error messages ('' where the run succeeded, NaN outputs where not)."""
        values = np.full((len(results), len(self.outputs)), np.nan)
        errors = []
        for i, r in enumerate(results):
            if isinstance(r, BaseException):
                errors.append(f"{type(r).__name__}: {r}")
                continue
            errors.append("")
            if self.maneuver == "braking":
                values[i] = (r.stopping_distance, r.stopped, r.chassis_strike)
            else:
                e = _core.path_error(r.path_x, r.path_y, list(self.nominal_x),
                                     list(self.nominal_y))
                values[i] = (e, r.rollover, r.heading_change, r.max_roll)
        return values, errors


def _run_chunk(model: ManeuverModel, rows: np.ndarray, seeds: np.ndarray,
               threads: int | None) -> tuple[np.ndarray, list[str]]:
    """One chunk, start to finish (the unit of work of both backends)."""
    results = maneuvers.run_batch(model.cases(rows, seeds.tolist()), threads)
    return model.metrics(results)


@dataclass
class StudyOutputs:
    """Outputs of a study's runs, in row order.

    Attributes:
        values: ``(N, len(outputs))`` array; NaN rows where a run failed.
        outputs: Column names.
        errors: Per row, '' or the failure's message.
        wall_time: Seconds spent in this call (loading finished chunks included).
        computed: Rows run in this call (the rest came from disk).
        damaged: Indices of the chunks found on disk unreadable or inconsistent (empty,
            truncated, of another shape or another study) and run again.
    """

    values: np.ndarray
    outputs: tuple[str, ...]
    errors: list[str]
    wall_time: float
    computed: int
    damaged: list[int] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def resumed(self) -> int:
        """Rows read from finished chunks on disk instead of run."""
        return len(self.errors) - self.computed

    @property
    def metric(self) -> np.ndarray:
        """The first output column (the study's metric)."""
        return self.values[:, 0]

    @property
    def failures(self) -> int:
        """Number of failed runs."""
        return sum(1 for e in self.errors if e)

    @property
    def runs_per_second(self) -> float:
        """Rows run per second of wall time in this call."""
        return self.computed / self.wall_time if self.wall_time > 0 else float("nan")


def resume_summary(results: Sequence[StudyOutputs]) -> dict[str, int]:
    """What a study's calls of :func:`evaluate` took from disk: ``resumed_runs`` (rows read
    from finished chunks) and ``damaged_chunks_rerun`` (chunks that could not be used and
    were run again)."""
    return {"resumed_runs": sum(r.resumed for r in results),
            "damaged_chunks_rerun": sum(len(r.damaged) for r in results)}


@functools.lru_cache(maxsize=1)
def _build_id() -> str:
    """SHA-256 of the compiled extension: chunks computed by another build of the simulator
    are never mixed with this one's."""
    h = hashlib.sha256()
    with open(_core.__file__, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def inputs_hash(model: ManeuverModel, matrix: np.ndarray, seeds: np.ndarray,
                chunk_size: int) -> str:
    """SHA-256 of everything that determines a study's chunks (the simulator build included)."""
    h = hashlib.sha256()
    h.update(f"format {FORMAT_VERSION} chunk {chunk_size} core {_core.__version__} "
             f"build {_build_id()}\n".encode())
    h.update(model.fingerprint().encode())
    h.update(np.ascontiguousarray(matrix, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(seeds, dtype="<u8").tobytes())
    return h.hexdigest()


#: Name of the file that records what a chunk folder holds.
MANIFEST = "manifest.json"

#: The files of a chunk folder the engine writes (with the manifest), and the temporary files
#: a hard kill during a write can leave (see ``_files.temporary_name``).
_CHUNK_NAME = re.compile(r"chunk_\d{5}\.npz")
_TEMPORARY_NAME = re.compile(r"\.(chunk_\d{5}|manifest)\.\d+\.tmp\.(npz|json)")


def _chunk_path(out: Path, i: int) -> Path:
    return out / f"chunk_{i:05d}.npz"


def _chunk_key(digest: str, i: int) -> str:
    """What a chunk stores to say which study and which chunk of it it holds."""
    return hashlib.sha256(f"{digest} chunk {i}".encode()).hexdigest()


def _write_chunk(out: Path, i: int, digest: str, values: np.ndarray, errors: list[str]) -> None:
    replace_atomically(_chunk_path(out, i), lambda tmp: np.savez(
        tmp, values=values, errors=np.asarray(errors, dtype=str),
        key=np.asarray(_chunk_key(digest, i))))


def _read_chunk(out: Path, i: int, digest: str, rows: int,
                width: int) -> tuple[np.ndarray, list[str]] | None:
    """A finished chunk, or None when it cannot be used as one: unreadable (empty, truncated,
    not an archive), of another shape or type, or written for another study or position."""
    path = _chunk_path(out, i)
    try:
        # The file is opened here so that it is closed whatever the reader raises.
        with open(path, "rb") as f, np.load(f, allow_pickle=False) as data:
            values = np.array(data["values"])
            errors = np.array(data["errors"])
            key = str(data["key"])
    except Exception:  # whatever a damaged file makes the reader raise
        return None
    if (values.dtype != np.float64 or values.shape != (rows, width) or errors.dtype.kind != "U"
            or errors.shape != (rows,) or key != _chunk_key(digest, i)):
        return None
    return values, [str(e) for e in errors]


def _read_manifest(out: Path) -> dict[str, Any]:
    """The manifest of a chunk folder; ``ValueError`` if it is not one the engine wrote."""
    path = out / MANIFEST
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: unreadable manifest ({exc}); this folder's chunks cannot be "
                         f"trusted: use another folder") from exc
    if not (isinstance(manifest, dict) and isinstance(manifest.get("hash"), str)
            and isinstance(manifest.get("chunks"), int) and "format" in manifest):
        raise ValueError(f"{path} is not the manifest of a chunk folder: use another folder")
    return manifest


def _prepare_folder(out: Path, digest: str, model: ManeuverModel, n: int,
                    chunk_size: int) -> None:
    out.mkdir(parents=True, exist_ok=True)
    if (out / MANIFEST).exists():
        old = _read_manifest(out)
        if old["format"] != FORMAT_VERSION:
            raise ValueError(f"{out} holds chunks of format {old['format']} (this engine writes "
                             f"format {FORMAT_VERSION}): use another folder or delete it")
        if old["hash"] != digest:
            raise ValueError(
                f"{out} holds chunks of a different study (hash {old['hash'][:12]}..., "
                f"this one {digest[:12]}...): use another folder or delete it")
        return
    strays = sorted(p.name for p in out.iterdir() if _CHUNK_NAME.fullmatch(p.name))
    if strays:
        # Chunk files without a manifest did not come from this engine's folder: neither use
        # nor overwrite them.
        raise ValueError(f"{out} holds chunk files but no {MANIFEST} ({', '.join(strays[:3])}"
                         f"{', ...' if len(strays) > 3 else ''}): use another folder")
    write_text_atomically(out / MANIFEST, json.dumps({
        "format": FORMAT_VERSION, "hash": digest, "rows": n, "chunk_size": chunk_size,
        "chunks": -(-n // chunk_size), "outputs": list(model.outputs),
        "maneuver": model.maneuver, "factors": list(model.factors),
        "core_version": _core.__version__}, indent=2) + "\n")


def is_chunk_folder(path: str | Path) -> bool:
    """Whether ``path`` is a folder with a manifest of this engine's chunk folders."""
    try:
        _read_manifest(Path(path))
    except ValueError:
        return False
    return True


def remove_chunk_folder(path: str | Path) -> list[Path]:
    """Removes a chunk folder the engine wrote, and only what it wrote there: the chunks its
    manifest counts, the temporary files of interrupted writes, then the manifest and the
    folder if nothing else is left in it. Returns the files removed; ``ValueError`` (removing
    nothing) if the folder has no manifest of the engine's."""
    out = Path(path)
    manifest = _read_manifest(out)
    removed = []
    for i in range(manifest["chunks"]):
        chunk = _chunk_path(out, i)
        if chunk.exists():
            chunk.unlink()
            removed.append(chunk)
    for stray in out.iterdir():
        if _TEMPORARY_NAME.fullmatch(stray.name) and stray.is_file():
            stray.unlink()
            removed.append(stray)
    (out / MANIFEST).unlink()
    removed.append(out / MANIFEST)
    if not any(out.iterdir()):
        out.rmdir()
    return removed


def evaluate(
    model: ManeuverModel,
    matrix: npt.ArrayLike,
    seeds: npt.ArrayLike | None = None,
    *,
    chunk_size: int = DEFAULT_CHUNK,
    out_dir: str | Path | None = None,
    backend: Literal["local", "ray"] = "local",
    threads: int | None = None,
    ray_address: str | None = None,
    progress: bool = True,
    on_chunk: Callable[[int], None] | None = None,
) -> StudyOutputs:
    """Evaluates ``model`` on every row of ``matrix`` (``N x len(model.factors)``) with terrain
    seeds ``seeds`` (``N`` non-negative integers; default all 0).

    Args:
        chunk_size: Rows per chunk (the unit of saving and of Ray tasks).
        out_dir: Folder for the chunks and the manifest (resume point); None keeps nothing.
        backend: ``"local"`` (rayon over this machine's cores) or ``"ray"``.
        threads: Rayon workers per chunk (None: all cores; with Ray, 1 per task by default).
        ray_address: Ray cluster address (None: start or reuse a local instance).
        progress: Show a tqdm progress bar (standard error).
        on_chunk: Called with each chunk's index once it is saved (for monitoring).
    """
    start = time.perf_counter()
    x = np.ascontiguousarray(np.asarray(matrix, dtype=np.float64))
    if x.ndim != 2 or x.shape[1] != len(model.factors):
        raise ValueError(f"matrix must be N x {len(model.factors)} ({list(model.factors)}), "
                         f"got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("matrix holds non-finite values")
    n = x.shape[0]
    s = np.zeros(n, dtype=np.uint64) if seeds is None else np.asarray(seeds)
    if s.shape != (n,) or (s.dtype.kind not in "iu") or (s.dtype.kind == "i" and np.any(s < 0)):
        raise ValueError(f"seeds must be {n} non-negative integers, got {s.dtype} {s.shape}")
    s = s.astype(np.uint64)
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    if backend not in ("local", "ray"):
        raise ValueError(f"backend must be `local` or `ray`, got {backend!r}")
    if threads is not None and threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    width = len(model.outputs)
    bounds = [(a, min(a + chunk_size, n)) for a in range(0, n, chunk_size)]
    values = np.full((n, width), np.nan)
    errors = [""] * n
    out = Path(out_dir) if out_dir is not None else None
    digest = ""
    todo = list(range(len(bounds)))
    damaged: list[int] = []
    if out is not None:
        digest = inputs_hash(model, x, s, chunk_size)
        _prepare_folder(out, digest, model, n, chunk_size)
        todo = []
        for i, (a, b) in enumerate(bounds):
            if not _chunk_path(out, i).exists():
                todo.append(i)
                continue
            done = _read_chunk(out, i, digest, b - a, width)
            if done is None:
                todo.append(i)
                damaged.append(i)
            else:
                values[a:b], errors[a:b] = done
    computed = sum(bounds[i][1] - bounds[i][0] for i in todo)

    from tqdm import tqdm  # type: ignore[import-untyped]

    bar = tqdm(total=n, initial=n - computed, unit="run", disable=not progress,
               desc=f"{model.maneuver}", smoothing=0.1)

    def finish(i: int, v: np.ndarray, e: list[str]) -> None:
        a, b = bounds[i]
        values[a:b], errors[a:b] = v, e
        if out is not None:
            try:
                _write_chunk(out, i, digest, v, e)
            except KeyboardInterrupt:
                # The chunk is finished: keep it (a write takes milliseconds), then stop.
                _write_chunk(out, i, digest, v, e)
                raise
        bar.update(b - a)
        if on_chunk is not None:
            on_chunk(i)

    try:
        if backend == "local":
            for i in todo:
                a, b = bounds[i]
                finish(i, *_run_chunk(model, x[a:b], s[a:b], threads))
        else:
            _run_on_ray(model, x, s, bounds, todo, threads, ray_address, finish)
    finally:
        bar.close()
    return StudyOutputs(values, model.outputs, errors, time.perf_counter() - start, computed,
                        damaged)


def ray_runtime_env() -> dict[str, Any]:
    """Ray ``runtime_env`` under which every worker imports this installed package, compiled
    extension included.

    Without it a worker imports whatever ``rough_terrain_env`` its path finds first: on a node
    without the package that fails, and a local worker, which Ray starts in the driver's working
    directory with that directory on its path, finds the sources there when the driver runs
    from a checkout, and they hold no compiled ``_core``. So the package goes as ``py_modules``
    and the workers start in an empty ``working_dir`` of their own. Pass it to
    ``ray.init(runtime_env=...)`` when you start Ray yourself; the Ray backend uses it when it
    starts Ray. The extension is built for this platform, so the cluster's nodes must share it
    (the usual case; otherwise install the package on them).
    """
    import tempfile

    import rough_terrain_env

    return {
        "py_modules": [str(Path(rough_terrain_env.__file__).resolve().parent)],
        "working_dir": tempfile.mkdtemp(prefix="rough_terrain_ray_"),
    }


def _run_on_ray(model: ManeuverModel, x: np.ndarray, s: np.ndarray,
                bounds: list[tuple[int, int]], todo: list[int], threads: int | None,
                address: str | None, finish: Callable[[int, np.ndarray, list[str]], None]) -> None:
    try:
        import ray
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ValueError(
            "backend `ray` needs Ray: pip install 'rough-terrain-env[cluster]'") from exc
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 configure_logging=False, runtime_env=ray_runtime_env())
    per_task = threads or 1
    task = ray.remote(num_cpus=per_task)(_run_chunk)
    model_ref = ray.put(model)
    pending = {task.remote(model_ref, x[a:b], s[a:b], per_task): i
               for i, (a, b) in ((i, bounds[i]) for i in todo)}
    try:
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                i = pending.pop(ref)
                v, e = ray.get(ref)
                finish(i, v, e)
    except KeyboardInterrupt:
        # Keep what the cluster has already finished, then stop the rest.
        ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=0)
        for ref in ready:
            i = pending.pop(ref)
            v, e = ray.get(ref)
            finish(i, v, e)
        raise
    finally:
        for ref in pending:
            ray.cancel(ref)
