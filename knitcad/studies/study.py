"""The study file of ``knitcad sweep``: a base case, the axes to vary, the outputs, validated whole.

A study is a TOML file (or the dict it parses to)::

    pattern = "jersey:4x4"          # the base case, keyed by the long options of `knitcad build`
    yarn-radius = 0.75

    [grid]                          # every combination is a case ...
    pattern = ["jersey:4x4", "seed:4x4"]
    wale-spacing = [15.9, 21.2, 26.5]

    # ... or an explicit list instead of [grid]:
    # [[case]]
    # yarn-radius = 0.6

    [outputs]                       # what every case writes (default: as `knitcad build`)
    formats = ["json", "step"]
    check = true

    [outputs.mesh]                  # mesh each case: the fields of knitcad.fea.options.MeshOptions,
    element-size = 0.375            # spelt as `knitcad mesh` spells them
    # run-ccx = true                # (in [outputs]) run CalculiX on each deck

    [outputs.stretch]               # stretch each case with the rod model: the long options of
    periodic = true                 # `knitcad stretch` (checked as knitcad.rod.options.StretchOptions
    load = "strain-xx"              # checks them); periodic builds each case's periodic cell
    strain = 0.5

:func:`load_study` checks everything that can be checked before a case runs
-- unknown keys, values of the wrong type, patterns that do not parse,
parameter sets that :class:`~knitcad.params.FabricParams` refuses, fabrics
the size estimate refuses -- and raises one :class:`~knitcad.errors.StudyError`
listing every problem, each with where it is (the case, or the table the
value is written in) and its key. Only the optimizer's failures are left to
run time.
"""

from __future__ import annotations

import difflib
import itertools
import math
import os
import sys
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from ..api.formats import DEFAULT_FORMATS, FORMAT_NAMES
from ..api.outputs import BuildOutputs
from ..errors import ParameterError, PatternError, StudyError, UsageError
from ..input_files import MAX_STUDY_FILE_BYTES, read_input
from ..knit.pattern import Pattern, read_pattern_file, resolve_pattern
from ..params import FabricParams
from ..sizing import (
    MeshEstimate,
    SizeError,
    Stage,
    available_megabytes,
    check_size,
    check_study_cases,
    estimate,
    is_quadratic,
    mesh_estimate,
    with_mesh,
)

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "CASE_KEYS",
    "OUTPUT_KEYS",
    "PARAMETER_KEYS",
    "Case",
    "Outputs",
    "Study",
    "load_study",
]

#: Study key -> the :class:`FabricParams` field it sets (the options of ``knitcad build``).
PARAMETER_KEYS: Mapping[str, str] = {
    "wale-spacing": "wale_spacing",
    "course-spacing": "course_spacing",
    "yarn-radius": "yarn_radius",
    "gap": "contact_gap",
}
#: The keys of a case (the base case, ``[grid]``, each ``[[case]]``).
CASE_KEYS: tuple[str, ...] = ("pattern", "pattern-file", *PARAMETER_KEYS)
#: The keys of ``[outputs]``.
OUTPUT_KEYS: tuple[str, ...] = (
    "formats",
    "check",
    "strict-cad",
    "preview",
    "mesh",
    "run-ccx",
    "ccx-timeout",
    "stretch",
)
#: ``[outputs.stretch]``: the long options of ``knitcad stretch`` (dashed) -> the type a study gives
#: them in; ``periodic`` builds the case's periodic cell, the rest are fields of StretchOptions.
STRETCH_KEYS: Mapping[str, tuple[type, ...]] = {
    "periodic": (bool,),
    "load": (str,),
    "strain": (float, int),
    "steps": (int,),
    "reference": (str,),
    "save-at": (list,),
    "refine": (int,),
    "loop-length": (float, int),
    "youngs-modulus": (float, int),
    "poisson-ratio": (float, int),
}
#: The tables of a study besides the base case's keys.
SECTIONS: tuple[str, ...] = ("grid", "case", "outputs")
#: The pattern of a case that names none (as ``knitcad build``).
DEFAULT_PATTERN = "paper"
#: MeshOptions fields a study does not set in ``[outputs.mesh]``: the STEP file is the case's own, and the
#: study sets the solver itself (`run-ccx` / `ccx-timeout` in [outputs], one thread per case in a worker).
_MESH_RESERVED = frozenset({"step_path", "run_ccx", "ccx_timeout", "threads"})


@dataclass(frozen=True)
class Outputs:
    """What every case of a study writes.

    Attributes
    ----------
    formats : tuple of str
        Files of :data:`knitcad.api.formats.FORMATS` (``step``, ``iges``, ``json``).
    check : bool
        Run the interference check (``knitcad build`` without ``--no-check``).
    strict_cad : bool
        Booleans everywhere (``--strict-cad``).
    preview : bool
        Write ``preview.png``.
    mesh : tuple of (str, value) pairs, or None
        Fields of :class:`knitcad.fea.options.MeshOptions` (snake_case), the
        overrides :meth:`knitcad.api.FabricModel.mesh` takes; None: no mesh.
    run_ccx : bool
        Run CalculiX on each case's deck.
    ccx_timeout : float
        Seconds CalculiX may run per case (not part of the case id: it does
        not change what a finished case holds).
    stretch : tuple of (str, value) pairs, or None
        Fields of :class:`knitcad.rod.options.StretchOptions` (snake_case), what
        :meth:`knitcad.api.FabricModel.stretch` takes; None: no stretch.
    periodic : bool
        Build each case's periodic cell (``periodic = true`` in ``[outputs.stretch]``).
    """

    formats: tuple[str, ...] = DEFAULT_FORMATS
    check: bool = True
    strict_cad: bool = False
    preview: bool = True
    mesh: tuple[tuple[str, Any], ...] | None = None
    run_ccx: bool = False
    ccx_timeout: float = 600.0
    stretch: tuple[tuple[str, Any], ...] | None = None
    periodic: bool = False

    @property
    def stretch_options(self) -> dict[str, Any]:
        """The keyword arguments of :meth:`~knitcad.api.FabricModel.stretch` (empty without a stretch)."""
        return dict(self.stretch or ())

    @property
    def build_outputs(self) -> BuildOutputs:
        """The build's own outputs, as ``knitcad build`` writes them (a mesh of the STEP solids needs the solids)."""
        return BuildOutputs(
            formats=self.formats,
            check=self.check,
            strict_cad=self.strict_cad,
            preview=self.preview,
            solids=self.mesh is not None,
        )

    @property
    def needs_solids(self) -> bool:
        """Whether a case builds the solids (check, STEP/IGES or a mesh)."""
        return self.build_outputs.needs_solids

    @property
    def mesh_options(self) -> dict[str, Any]:
        """The overrides of :meth:`~knitcad.api.FabricModel.mesh`, MeshOptions fields (empty without a mesh)."""
        return dict(self.mesh or ())

    def stages(self) -> tuple[Stage, ...]:
        """The stages a case runs, for the size estimate."""
        return (
            self.build_outputs.stages()
            + ((Stage.MESH,) if self.mesh is not None else ())
            + ((Stage.STRETCH,) if self.stretch is not None else ())
        )

    def as_dict(self) -> dict[str, Any]:
        """The outputs that make a case's results (part of its id), JSON-ready."""
        return {
            "formats": list(self.formats),
            "check": self.check,
            "strict_cad": self.strict_cad,
            "preview": self.preview,
            "mesh": None if self.mesh is None else dict(self.mesh),
            "run_ccx": self.run_ccx,
            "stretch": None if self.stretch is None else dict(self.stretch),
            "periodic": self.periodic,
        }


@dataclass(frozen=True)
class Case:
    """One case of a study: a pattern and its parameters.

    Attributes
    ----------
    number : int
        Its place in the study, from 1.
    inputs : tuple of (str, value) pairs
        The case's keys as the study gives them (base case merged with its
        grid values or ``[[case]]`` table).
    pattern : Pattern
        The stitch pattern.
    params : FabricParams
        The stitch dimensions (validated).
    label : str
        ``case 3 (pattern=jersey:4x4, yarn-radius=0.9)``: its number and the
        values that vary across the study.
    """

    number: int
    inputs: tuple[tuple[str, Any], ...]
    pattern: Pattern
    params: FabricParams
    label: str

    @property
    def pattern_spec(self) -> str:
        """The pattern as the study wrote it (a preset, a literal or the pattern file)."""
        values = dict(self.inputs)
        return str(values.get("pattern", values.get("pattern-file", DEFAULT_PATTERN)))


@dataclass(frozen=True)
class Study:
    """A validated study: its cases, in order, and what each writes.

    Attributes
    ----------
    name : str
        The file it was read from (or ``study`` for a dict).
    cases : tuple of Case
        The cases, in the file's order (grid: the last key varies fastest).
    outputs : Outputs
        What every case writes.
    axes : tuple of str
        The study keys whose value differs between cases.
    seconds : float
        The cases' estimated time, summed (one worker; :func:`knitcad.sizing.estimate`).
    """

    name: str
    cases: tuple[Case, ...]
    outputs: Outputs = field(default_factory=Outputs)
    axes: tuple[str, ...] = ()
    seconds: float = 0.0


class _Bad:
    """A value that failed its check (the problem is recorded once, where it is written)."""


_BAD = _Bad()


@dataclass(frozen=True)
class _PatternValue:
    """A checked pattern key: the text as written and the pattern it gives."""

    text: str
    pattern: Pattern


class _Checker:
    """Collects every problem of a study file (one line each)."""

    def __init__(self, base_dir: Path) -> None:
        self.base_dir = base_dir
        self.problems: list[str] = []
        self._patterns: dict[tuple[str, str], Pattern | str] = {}  # a pattern, or why it fails

    def add(self, where: str, key: str, message: str) -> None:
        self.problems.append(f"{where}: {key}: {message}" if key else f"{where}: {message}")

    def unknown_keys(self, where: str, table: Mapping[str, Any], known: Sequence[str]) -> None:
        for key in table:
            if key not in known:
                close = difflib.get_close_matches(str(key).replace("_", "-"), known, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else f"; known: {', '.join(known)}"
                self.add(where, str(key), f"unknown key{hint}")

    def value(self, where: str, key: str, value: Any) -> Any:
        """Return the checked value of a case key, or ``_BAD`` (problem recorded)."""
        if key in PARAMETER_KEYS:
            return self.number(where, key, value, allow_zero=(key == "gap"))
        if not isinstance(value, str):
            self.add(where, key, f"must be a string, got {_show(value)}")
            return _BAD
        memo = (key, value)
        if memo not in self._patterns:
            try:
                if key == "pattern":
                    self._patterns[memo] = resolve_pattern(value)
                else:
                    path = Path(value) if os.path.isabs(value) else self.base_dir / value
                    self._patterns[memo] = read_pattern_file(path)
            except (PatternError, UsageError, OSError) as exc:
                self._patterns[memo] = _one_line(exc)
        found = self._patterns[memo]
        if isinstance(found, str):
            self.add(where, key, found)
            return _BAD
        return _PatternValue(value, found)

    def number(self, where: str, key: str, value: Any, *, allow_zero: bool = False) -> float | _Bad:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.add(where, key, f"must be a number, got {_show(value)}")
            return _BAD
        if not math.isfinite(value):
            self.add(where, key, f"must be finite, got {value!r}")
            return _BAD
        if value < 0 or (value == 0 and not allow_zero):
            self.add(where, key, f"must be {'zero or ' if allow_zero else ''}positive, got {value:g}")
            return _BAD
        return float(value)

    def flag(self, where: str, key: str, value: Any) -> bool:
        if not isinstance(value, bool):
            self.add(where, key, f"must be true or false, got {_show(value)}")
            return False
        return value

    def case_table(self, where: str, table: Any, known: Sequence[str] = CASE_KEYS) -> dict[str, Any]:
        """Check the keys and values of one case table; return its checked values."""
        if not isinstance(table, Mapping):
            self.add(where, "", f"must be a table of case keys, got {_show(table)}")
            return {}
        self.unknown_keys(where, table, known)
        if "pattern" in table and "pattern-file" in table:
            self.add(where, "pattern-file", "give pattern or pattern-file, not both")
        return {k: self.value(where, k, v) for k, v in table.items() if k in CASE_KEYS}


def _show(value: Any) -> str:
    if isinstance(value, Mapping):
        return "a table"
    if isinstance(value, list):
        return "a list"
    return repr(value)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _merge(base: Mapping[str, Any], override: Mapping[str, Any]) -> dict[str, Any]:
    """The base case with ``override``'s keys; a pattern or pattern-file given replaces both of the base's."""
    merged = dict(base)
    if "pattern" in override or "pattern-file" in override:
        merged.pop("pattern", None)
        merged.pop("pattern-file", None)
    merged.update(override)
    return merged


def _key_of(message: str) -> str:
    """The study key a FabricParams message is about (the first field it names)."""
    found = [(message.find(field_name), key) for key, field_name in PARAMETER_KEYS.items() if field_name in message]
    return min(found)[1] if found else "parameters"


def _in_keys(message: str) -> str:
    for key, field_name in PARAMETER_KEYS.items():
        message = message.replace(field_name, key)
    return message


def _outputs(chk: _Checker, table: Any) -> Outputs:
    where = "[outputs]"
    if table is None:
        return Outputs()
    if not isinstance(table, Mapping):
        chk.add(where, "", f"must be a table, got {_show(table)}")
        return Outputs()
    chk.unknown_keys(where, table, OUTPUT_KEYS)
    d = Outputs()
    formats = d.formats
    if "formats" in table:
        raw = table["formats"]
        items = [s.strip() for s in raw.split(",")] if isinstance(raw, str) else raw
        if not isinstance(items, list) or not all(isinstance(s, str) for s in items):
            chk.add(where, "formats", f"must be a list of format names, got {_show(raw)}")
        else:
            names = [s.strip().lower() for s in items if s.strip()]
            bad = [s for s in names if s not in FORMAT_NAMES]
            if bad:
                chk.add(where, "formats", f"unknown format(s) {', '.join(bad)}; choose from {', '.join(FORMAT_NAMES)}")
            elif (
                not names
                and not table.get("preview", True)
                and not table.get("mesh", False)
                and not table.get("stretch", False)
            ):
                chk.add(
                    where, "formats", "is empty, and neither preview nor mesh is written: the cases would write nothing"
                )
            formats = tuple(f for f in FORMAT_NAMES if f in names)
    check = chk.flag(where, "check", table.get("check", d.check))
    strict_cad = chk.flag(where, "strict-cad", table.get("strict-cad", d.strict_cad))
    preview = chk.flag(where, "preview", table.get("preview", d.preview))
    run_ccx = chk.flag(where, "run-ccx", table.get("run-ccx", d.run_ccx))
    timeout = chk.number(where, "ccx-timeout", table.get("ccx-timeout", d.ccx_timeout))
    if strict_cad and not check:
        chk.add(where, "strict-cad", "needs check = true (strict-cad makes the interference check strict)")
    mesh = _mesh_options(chk, table.get("mesh", False))
    if run_ccx and mesh is None:
        chk.add(where, "run-ccx", "needs a mesh: set mesh = true or an [outputs.mesh] table")
    stretch, periodic = _stretch_options(chk, table.get("stretch"))
    return Outputs(
        formats=formats,
        check=check,
        strict_cad=strict_cad,
        preview=preview,
        mesh=mesh,
        run_ccx=run_ccx,
        ccx_timeout=timeout if isinstance(timeout, float) else d.ccx_timeout,
        stretch=stretch,
        periodic=periodic,
    )


def _stretch_options(chk: _Checker, value: Any) -> tuple[tuple[tuple[str, Any], ...] | None, bool]:
    """Check ``[outputs.stretch]`` as ``knitcad stretch`` checks its options (through StretchOptions).

    Returns the StretchOptions fields (None: no stretch) and whether the cases are periodic cells.
    """
    where = "[outputs.stretch]"
    if value is None:
        return None, False
    if not isinstance(value, Mapping):
        chk.add("[outputs]", "stretch", f"must be a table of the options of knitcad stretch, got {_show(value)}")
        return None, False
    chk.unknown_keys(where, value, tuple(STRETCH_KEYS))
    options: list[tuple[str, Any]] = []
    periodic = False
    bad = False
    for key, v in value.items():
        kinds = STRETCH_KEYS.get(key)
        if kinds is None:
            bad = True
            continue
        if isinstance(v, bool) and bool not in kinds or not isinstance(v, kinds):
            words = {bool: "true or false", str: "a string", int: "an integer", float: "a number", list: "a list"}
            chk.add(where, key, f"must be {words[kinds[0]]}, got {_show(v)}")
            bad = True
        elif key == "periodic":
            periodic = bool(v)
        elif key == "save-at" and isinstance(v, list):
            if not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                chk.add(where, key, f"must be a list of strains, got {_show(v)}")
                bad = True
            else:
                options.append(("save_at", tuple(float(x) for x in v)))
        else:
            options.append((key.replace("-", "_"), v))
    if "load" not in value:
        chk.add(where, "load", "is required (as knitcad stretch --load)")
        bad = True
    if bad:
        return tuple(options), periodic
    from ..loads import LoadName
    from ..rod.options import StretchOptions  # light: the standard library and knitcad.loads

    try:
        opts = StretchOptions(**dict(options))
    except ParameterError as exc:
        message = _one_line(exc)
        key = next((k for k in value if message.startswith(k.replace("-", " "))), "")
        chk.add(where, key, message)
        return tuple(options), periodic
    load = LoadName(opts.load)
    if load.periodic and not periodic:
        chk.add(where, "periodic", f"load {load.value} stretches a periodic cell: set periodic = true")
    elif not load.periodic and periodic:
        chk.add(where, "periodic", f"load {load.value} pulls a fabric with free edges: drop periodic = true")
    return tuple(options), periodic


def _mesh_options(chk: _Checker, value: Any) -> tuple[tuple[str, Any], ...] | None:
    """Check ``[outputs.mesh]`` against the fields of :class:`~knitcad.fea.options.MeshOptions` and their types."""
    where = "[outputs.mesh]"
    if value is False:
        return None
    if value is True:
        return ()
    if not isinstance(value, Mapping):
        chk.add("[outputs]", "mesh", f"must be true, false or a table of mesh options, got {_show(value)}")
        return None
    from ..fea.options import MeshOptions  # light: the fields are the list of options, whatever it grows to

    kinds = _mesh_kinds()
    chk.unknown_keys(where, value, tuple(kinds))
    options = []
    for key, v in value.items():
        if key not in kinds:
            continue
        problem = _kind_problem(v, kinds[key])
        if problem:
            chk.add(where, key, problem)
        elif isinstance(v, float) and not math.isfinite(v):
            chk.add(where, key, f"must be finite, got {v!r}")
        else:
            options.append((key.replace("-", "_"), v))
    if len(options) == len(value):
        try:  # what the values say, alone and together (a load's name, element type within the family...)
            MeshOptions(**dict(options))
        except ParameterError as exc:
            message = _one_line(exc)
            key = next((k for k in value if message.startswith(k.replace("-", " "))), "")
            chk.add(where, key, message)
    return tuple(options)


#: Type -> the TOML values that fit it (as a study's messages name them).
_TYPE_WORDS = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}


def _mesh_kinds() -> dict[str, tuple[Any, ...]]:
    """Study key (dashed) -> the types its MeshOptions field admits (None left out; empty: any value)."""
    import dataclasses
    import typing

    from ..fea.options import MeshOptions

    hints = typing.get_type_hints(MeshOptions)
    kinds = {}
    for f in dataclasses.fields(MeshOptions):
        if f.name in _MESH_RESERVED:
            continue
        hint = hints[f.name]
        members = typing.get_args(hint) if typing.get_origin(hint) in (typing.Union, types.UnionType) else (hint,)
        kinds[f.name.replace("_", "-")] = tuple(m for m in members if m is not type(None))
    return kinds


def _kind_problem(value: Any, kinds: tuple[Any, ...]) -> str | None:
    """Why ``value`` fits none of ``kinds`` (None: it fits, or the field's types are not a study's to check)."""
    if any(isinstance(k, type) and isinstance(value, k) and not (k is int and isinstance(value, bool)) for k in kinds):
        return None
    if any(k is float for k in kinds) and isinstance(value, int) and not isinstance(value, bool):
        return None  # TOML writes 1 for 1.0
    # An enum is given by its name (a string); MeshOptions says which names it takes.
    enums = any(isinstance(k, type) and issubclass(k, Enum) for k in kinds)
    if enums and isinstance(value, str):
        return None
    words = {_TYPE_WORDS[k] for k in kinds if k in _TYPE_WORDS} | ({"a string"} if enums else set())
    if not words:
        return None  # e.g. a material: given in Python, checked by MeshOptions
    return f"must be {' or '.join(sorted(words))}, got {_show(value)}"


def _written(merged: Mapping[str, Any]) -> dict[str, Any]:
    """A case's keys as the study wrote them (a pattern's text, not its stitches)."""
    return {k: (v.text if isinstance(v, _PatternValue) else v) for k, v in merged.items()}


def _labels(written: Sequence[Mapping[str, Any]]) -> tuple[list[str], tuple[str, ...]]:
    """Each case's label, and the keys whose written value differs between cases."""
    axes = tuple(k for k in CASE_KEYS if len({repr(w.get(k)) for w in written}) > 1)
    labels = []
    for n, w in enumerate(written, start=1):
        shown = ", ".join(f"{k}={w[k]}" for k in axes if k in w)
        labels.append(f"case {n}" + (f" ({shown})" if shown else ""))
    return labels, axes


def _cases(chk: _Checker, data: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The merged, checked inputs of every case (each value checked where it is written)."""
    base = chk.case_table("study", {k: v for k, v in data.items() if k not in SECTIONS}, (*CASE_KEYS, *SECTIONS))
    grid, listed = data.get("grid"), data.get("case")
    if grid is not None and listed is not None:
        chk.add("study", "", "give [grid] or [[case]] tables, not both")
        return []
    if grid is not None:
        if not isinstance(grid, Mapping) or not grid:
            chk.add("[grid]", "", "must be a table of lists, one list of values per key to vary")
            return []
        chk.unknown_keys("[grid]", grid, CASE_KEYS)
        if "pattern" in grid and "pattern-file" in grid:
            chk.add("[grid]", "pattern-file", "vary pattern or pattern-file, not both")
        axes: list[list[tuple[str, Any]]] = []
        for key, values in grid.items():
            if key not in CASE_KEYS:
                continue
            if not isinstance(values, list) or not values:
                chk.add("[grid]", key, f"must be a non-empty list of values, got {_show(values)}")
                continue
            axes.append([(key, chk.value(f"[grid] value {i}", key, v)) for i, v in enumerate(values, start=1)])
        return [_merge(base, dict(combo)) for combo in itertools.product(*axes)]
    if listed is not None:
        if not isinstance(listed, list) or not listed:
            chk.add("[[case]]", "", "must be a list of case tables ([[case]] sections)")
            return []
        return [_merge(base, chk.case_table(f"[[case]] {n}", t)) for n, t in enumerate(listed, start=1)]
    return [base]


def _mesh_estimate(pattern: Pattern, params: FabricParams, options: Mapping[str, Any]) -> MeshEstimate:
    """A case's mesh counted from ``[outputs.mesh]`` (element size, elements around, the element family)."""
    elements = str(options.get("elements", "hex"))
    element_type = options.get("element_type")
    order = options.get("order", 1)
    size = options.get("element_size")
    around = options.get("around", 8)
    return mesh_estimate(
        pattern.n_cols * pattern.n_rows,
        params.peirce_loop_length,
        params.yarn_radius,
        elements=elements,
        element_size=float(size) if isinstance(size, (int, float)) and not isinstance(size, bool) else None,
        around=int(around) if isinstance(around, int) and not isinstance(around, bool) else 8,
        quadratic=is_quadratic(
            elements, element_type if isinstance(element_type, str) else None, order if order in (1, 2) else 1
        ),
    )


def count_cases(data: Mapping[str, Any]) -> int:
    """How many cases a study's table makes, counted before any is built (values not checked)."""
    grid, listed = data.get("grid"), data.get("case")
    if isinstance(grid, Mapping):
        return math.prod(len(v) for k, v in grid.items() if k in CASE_KEYS and isinstance(v, list) and v)
    if isinstance(listed, list):
        return len(listed)
    return 1


def load_study(
    source: str | os.PathLike[str] | Mapping[str, Any],
    *,
    force_size: bool = False,
    base_dir: str | os.PathLike[str] | None = None,
) -> Study:
    """Read and check a study; raise one error listing every problem.

    Parameters
    ----------
    source : path or mapping
        A STUDY.toml file, or the dict such a file parses to.
    force_size : bool
        Accept cases the size estimate refuses (``--force-size``).
    base_dir : path, optional
        Where relative ``pattern-file`` paths start (default: the study
        file's folder, or the working directory for a dict).

    Returns
    -------
    Study
        The cases and outputs.

    Raises
    ------
    StudyError
        Every problem found, each naming its case (or table) and key.
    SizeError
        The study has more than :data:`knitcad.sizing.MAX_STUDY_CASES` cases (counted first).
    UsageError
        The file cannot be read.
    """
    if isinstance(source, Mapping):
        name, data = "study", dict(source)
        folder = Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        path = Path(source)
        name = str(path)
        folder = Path(base_dir) if base_dir is not None else path.parent
        data_bytes = read_input(path, "study file", MAX_STUDY_FILE_BYTES)
        try:
            text = data_bytes.decode("utf-8")
        except UnicodeDecodeError:
            raise UsageError(f"study file {path} is not UTF-8 text") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise StudyError(name, [f"not valid TOML: {_one_line(exc)}"]) from exc
    check_study_cases(count_cases(data), force=force_size)
    chk = _Checker(folder)
    merged = _cases(chk, data)
    outputs = _outputs(chk, data.get("outputs"))
    written = [_written(m) for m in merged]
    labels, axes = _labels(written)
    cases: list[Case] = []
    seen: dict[tuple[str, tuple[float, ...]], str] = {}
    available = available_megabytes()  # once: a grid of thousands of cases read /proc/meminfo for each
    # The mesh is counted from its own options (with_mesh); a stretch by its stage.
    stages = outputs.build_outputs.stages() + ((Stage.STRETCH,) if outputs.stretch is not None else ())
    total_seconds = 0.0
    for n, (m, w, label) in enumerate(zip(merged, written, labels, strict=True), start=1):
        if any(isinstance(v, _Bad) for v in m.values()):
            continue  # its bad value is reported where it is written
        given = m.get("pattern", m.get("pattern-file"))
        pattern = given.pattern if isinstance(given, _PatternValue) else resolve_pattern(DEFAULT_PATTERN)
        try:
            params = FabricParams(**{field_name: m[k] for k, field_name in PARAMETER_KEYS.items() if k in m})
        except ParameterError as exc:
            msg = _one_line(exc)
            chk.add(label, _key_of(msg), _in_keys(msg))
            continue
        est = estimate(pattern.n_cols * pattern.n_rows, stages, periodic=outputs.periodic)
        what = f"pattern {pattern.n_cols} x {pattern.n_rows}"
        if outputs.mesh is not None:
            mesh = _mesh_estimate(pattern, params, outputs.mesh_options)
            est = with_mesh(est, mesh)
            what += f" meshed into about {mesh.nodes:,.3g} nodes"
        if not force_size:
            try:
                check_size(est, what=what, flag="--force-size", available=available)
            except SizeError as exc:
                chk.add(label, "pattern", _one_line(exc))
                continue
        same = (pattern.to_string(), tuple(params.as_dict().values()))
        if same in seen:
            chk.add(label, "", f"is the same fabric as {seen[same]} (same pattern and parameters)")
            continue
        seen[same] = f"case {n}"
        total_seconds += est.seconds
        cases.append(Case(number=n, inputs=tuple(w.items()), pattern=pattern, params=params, label=label))
    if chk.problems:
        raise StudyError(name, chk.problems)
    if not cases:
        raise StudyError(name, ["no case to run"])
    return Study(name=name, cases=tuple(cases), outputs=outputs, axes=axes, seconds=total_seconds)
