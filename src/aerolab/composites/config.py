"""The stacking-sequence problem file: a user's TOML description of a box beam, its loads and
the design space, read into a `aerolab.composites.stacking.BoxStackingProblem`.

`EXAMPLE_CONFIG` shows every table; `problem_from_config` builds the problem from the parsed
tables (`aerolab.tomlfile.read_toml` reads a file) and `anneal_settings` picks the ``[anneal]``
values. Errors are `InputError` messages that name the file and the key.
"""

from __future__ import annotations

from pathlib import Path

from aerolab.errors import InputError

EXAMPLE_CONFIG = """\
# aerolab laminate optimize: lower-level problem of the proprotor study (SI units)
[material]
preset = "as4-3501-6"        # or: file = "my-ply.toml", or the keys E1, E2, ... inline

[beam]
length = 4.0                 # m, clamped at the root
width = 0.15                 # box mid-surface width (chordwise), m; or one value per station
height = 0.04                # box mid-surface height, m
stations = 11
configuration = "cus"        # "cus" or "cas"

[loads]
tip_force = [40e3, 150.0, 60.0]   # axial, flap, lag (N)
tip_moment = [0.0, 0.0, 0.0]      # torque, flap, lag (N m)
p_flap = 200.0                    # N/m
p_lag = 40.0                      # N/m
m_twist = 15.0                    # N m/m

[design]
angles = [0, 15, 30, 45, 90]
pairs = 6
same_sign = true
balance = false
max_contiguous = 4
reference_horizontal = "[0_4/+-15_2/+-45_2]s"
reference_vertical = "[0_4/+-15_2/+-45_2]s"
rho = 50.0
safety_factor = 1.5

[anneal]
seed = 1
maxfev = 2000
options = { cooling = 0.85 }
"""


_SECTIONS = {
    "material": None,
    "beam": {"length", "width", "height", "stations", "configuration"},
    "loads": {"tip_force", "tip_moment", "p_axial", "p_flap", "p_lag", "m_twist"},
    "design": {
        "angles",
        "pairs",
        "same_sign",
        "balance",
        "max_contiguous",
        "reference_horizontal",
        "reference_vertical",
        "rho",
        "safety_factor",
        "f12_star",
        "strength_stations",
    },
    "anneal": {"seed", "maxfev", "options"},
}


def _check_keys(cfg: dict, where: str) -> None:
    unknown = sorted(set(cfg) - set(_SECTIONS))
    if unknown:
        raise InputError(f"{where}: unknown section(s) {', '.join(unknown)}")
    for name, keys in _SECTIONS.items():
        if keys is None or name not in cfg:
            continue
        if not isinstance(cfg[name], dict):
            raise InputError(f"{where}: [{name}] must be a table")
        bad = sorted(set(cfg[name]) - keys)
        if bad:
            raise InputError(f"{where}: unknown key(s) in [{name}]: {', '.join(bad)}")


def _config_material(cfg: dict, where: Path):
    from aerolab.composites.materials import get_material, material_from_mapping

    sec = dict(cfg.get("material", {}))
    thickness = sec.pop("ply_thickness", None)
    if "preset" in sec:
        mat = get_material(str(sec.pop("preset")))
    elif "file" in sec:
        path = Path(str(sec.pop("file")))
        mat = get_material(path if path.is_absolute() else where.parent / path)
    elif sec:
        mat = material_from_mapping(sec, where=f"{where} [material]")
        sec = {}
    else:
        raise InputError(f"{where}: [material] needs preset, file or the material keys")
    if sec and ("preset" in cfg["material"] or "file" in cfg["material"]):
        raise InputError(f"{where}: unknown key(s) in [material]: {', '.join(sorted(sec))}")
    if thickness is not None:
        if not isinstance(thickness, int | float) or thickness <= 0:
            raise InputError(f"{where}: [material] ply_thickness must be a positive number")
        mat = mat.with_thickness(float(thickness))
    return mat


def problem_from_config(cfg: dict, where: str | Path = "config"):
    """Build a `BoxStackingProblem` from a parsed TOML configuration (see ``optimize --help``).

    Raises
    ------
    InputError
        For unknown sections or keys, missing values or wrong values; the message names the key.
    """
    from aerolab.composites.laminate import parse_layup
    from aerolab.composites.stacking import BoxStackingProblem, PlyPairSpace, pairs_from_half

    where = Path(where)
    _check_keys(cfg, str(where))
    mat = _config_material(cfg, where)
    beam = cfg.get("beam", {})
    loads = cfg.get("loads", {})
    design = cfg.get("design", {})
    for key in ("length", "width", "height"):
        if key not in beam:
            raise InputError(f"{where}: [beam] needs {key}")
    space = PlyPairSpace(
        angles_deg=tuple(design.get("angles", (0, 15, 30, 45, 90))),
        n_pairs=int(design.get("pairs", 6)),
        same_sign=bool(design.get("same_sign", False)),
    )

    def reference(key: str):
        if key not in design:
            return None
        angles = parse_layup(str(design[key]))
        n = 4 * space.n_pairs
        if len(angles) != n or angles != angles[::-1]:
            raise InputError(f"{where}: [design] {key} must be a symmetric laminate of {n} plies")
        return pairs_from_half(angles[: n // 2])

    ref_h, ref_v = reference("reference_horizontal"), reference("reference_vertical")
    if (ref_h is None) != (ref_v is None):
        ref_h, ref_v = ref_h or ref_v, ref_v or ref_h
    refs = None if ref_h is None else (ref_h, ref_v)
    contiguous = design.get("max_contiguous", 4)
    try:
        return BoxStackingProblem(
            material=mat,
            length=beam["length"],
            width=beam["width"],
            height=beam["height"],
            n_stations=int(beam.get("stations", 11)),
            configuration=str(beam.get("configuration", "cus")),
            tip_force=tuple(loads.get("tip_force", (0.0, 0.0, 0.0))),
            tip_moment=tuple(loads.get("tip_moment", (0.0, 0.0, 0.0))),
            p_axial=loads.get("p_axial", 0.0),
            p_flap=loads.get("p_flap", 0.0),
            p_lag=loads.get("p_lag", 0.0),
            m_twist=loads.get("m_twist", 0.0),
            space=space,
            reference=refs,
            rho=float(design.get("rho", 50.0)),
            safety_factor=float(design.get("safety_factor", 1.0)),
            f12_star=float(design.get("f12_star", -0.5)),
            strength_stations=tuple(design.get("strength_stations", (0,))),
            balance=bool(design.get("balance", False)),
            max_contiguous=None if contiguous in (None, 0, False) else int(contiguous),
        )
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where}: wrong value in the problem description ({exc})") from None


def anneal_settings(
    cfg: dict, where: str | Path = "config", seed: int | None = None, maxfev: int | None = None
) -> tuple[int | None, int, dict | None]:
    """``(seed, maxfev, options)`` of the ``[anneal]`` table; ``seed``, ``maxfev`` override it."""
    ann = cfg.get("anneal", {})
    seed = seed if seed is not None else ann.get("seed")
    maxfev = maxfev if maxfev is not None else ann.get("maxfev", 2000)
    options = ann.get("options")
    if options is not None and not isinstance(options, dict):
        raise InputError(f"{where}: [anneal] options must be a table")
    return seed, maxfev, options
