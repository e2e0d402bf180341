"""Airfoil geometry: NACA formulas, coordinate files and their errors, repaneling, CST and
Hicks-Henne."""

from __future__ import annotations

import numpy as np
import pytest

from aerolab.airfoil import Airfoil, naca
from aerolab.airfoil.files import AirfoilFileError, read
from aerolab.airfoil.parameterization import CST, HicksHenne, parse_spec
from aerolab.errors import InputError


def dense_max(a: Airfoil, f):
    xs = np.linspace(0.0, 1.0, 20001)
    v = f(xs)
    k = int(np.argmax(v))
    return xs[k], v[k]


def test_naca0012_thickness_and_trailing_edge():
    a = naca("0012", 400)
    assert a.n_points == 401 and a.le_index == 200
    np.testing.assert_allclose(a.y, -a.y[::-1], atol=1e-15)  # symmetric
    x, t = dense_max(a, a.thickness)
    assert t == pytest.approx(0.12, abs=1e-4)
    assert x == pytest.approx(0.30, abs=0.01)
    # 2 * 5 t (0.2969 - 0.1260 - 0.3516 + 0.2843 - 0.1015) at x = 1
    assert a.te_gap == pytest.approx(0.00252, abs=1e-8)
    assert naca("0012", closed_te=True).te_gap == pytest.approx(0.0, abs=1e-12)


def test_naca2412_camber_line():
    a = naca("NACA 2412", 400)
    x, c = dense_max(a, a.camber)
    assert c == pytest.approx(0.02, abs=1e-4)
    assert x == pytest.approx(0.4, abs=0.02)
    assert a.name == "NACA 2412"


def test_naca5_simple_camber_peaks_at_design_position():
    # 23012: design CL 0.3, maximum camber at p = 0.15, where the cubic's slope vanishes:
    # yc(p) = k1/6 (p^3 - 3 m p^2 + m^2 (3 - m) p) = 0.018385 with m = 0.2025, k1 = 15.957
    from aerolab.airfoil.naca import camber5

    xs = np.linspace(0, 1, 20001)
    yc, dyc = camber5(xs, 0.3, 0.15, reflex=False)
    assert xs[np.argmax(yc)] == pytest.approx(0.15, abs=2e-3)
    assert yc.max() == pytest.approx(0.018385, abs=2e-5)
    # continuity of value and slope at the joint x = m
    k = np.searchsorted(xs, 0.2025)
    assert abs(yc[k] - yc[k - 1]) < 1e-5 and abs(dyc[k] - dyc[k - 1]) < 1e-3
    # reflexed 23112 line: ends at zero, crosses below zero before the trailing edge? no: reflex
    yr, _ = camber5(xs, 0.3, 0.15, reflex=True)
    assert abs(yr[0]) < 1e-12 and abs(yr[-1]) < 1e-9


def test_naca_rejects_bad_codes():
    for bad in ("12", "NACA 24x2", "23512", "63-212"):
        with pytest.raises(InputError):
            naca(bad)


def test_airfoil_is_immutable_and_validates():
    a = naca("0012", 40)
    with pytest.raises(ValueError):
        a.x[0] = 2.0
    with pytest.raises(InputError, match="at least 10"):
        Airfoil(np.arange(5.0), np.zeros(5))
    with pytest.raises(InputError, match="NaN"):
        Airfoil(np.r_[np.nan, np.arange(11.0)], np.zeros(12))


def test_repanel_keeps_the_shape_and_counts():
    a = naca("2412", 400)
    b = naca("2412", 60).repanel(120)
    assert b.n_points == 121 and b.le_index == 60
    xs = np.linspace(0.02, 0.98, 50)
    np.testing.assert_allclose(b.thickness(xs), a.thickness(xs), atol=2e-4)
    np.testing.assert_allclose(b.le_point, a.le_point, atol=2e-4)
    u = a.repanel(40, spacing="uniform")
    steps = np.hypot(np.diff(u.x), np.diff(u.y))
    assert steps[:15].std() / steps[:15].mean() < 1e-3
    with pytest.raises(InputError):
        a.repanel(40, spacing="random")


def test_normalize_undoes_scale_rotation_translation():
    a = naca("4415", 120)
    moved = Airfoil(a.x * 2.5 + 3.0, a.y * 2.5 - 1.0, "moved").rotate(7.0, about=(3.0, -1.0))
    back = moved.normalize()
    assert back.chord == pytest.approx(1.0, abs=1e-9)
    np.testing.assert_allclose(back.x, a.normalize().x, atol=1e-7)
    np.testing.assert_allclose(back.y, a.normalize().y, atol=1e-7)


def test_set_te_gap():
    a = naca("0012", 100)
    b = a.set_te_gap(0.01)
    assert b.te_gap == pytest.approx(0.01, abs=1e-9)
    assert a.set_te_gap(0.0).te_gap == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(b.le_point, a.le_point, atol=1e-6)
    with pytest.raises(InputError):
        a.set_te_gap(-0.1)


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_selig_and_lednicer_round_trip(tmp_path):
    a = naca("2412", 80)
    s = read(a.to_file(tmp_path / "s.dat"))
    assert s.name == "NACA 2412"
    np.testing.assert_allclose(s.x, a.x, atol=1e-8)
    np.testing.assert_allclose(s.y, a.y, atol=1e-8)
    path = a.to_file(tmp_path / "l.dat", fmt="lednicer")
    assert path.read_text().splitlines()[1].split() == ["41.", "41."]
    b = read(path)
    np.testing.assert_allclose(b.x, a.x, atol=1e-8)
    np.testing.assert_allclose(b.y, a.y, atol=1e-8)


def test_reversed_file_is_fixed(tmp_path):
    a = naca("2412", 60)
    b = read(a.reversed().to_file(tmp_path / "r.dat"))
    np.testing.assert_allclose(b.y, a.y, atol=1e-8)


def _lines(a):
    return "\n".join(f"{x:.6f} {y:.6f}" for x, y in zip(a.x, a.y, strict=True))


def test_bad_files_name_file_and_line(tmp_path):
    a = naca("0012", 20)
    body = _lines(a).splitlines()
    p = write(tmp_path, "text.dat", "my foil\n" + "\n".join(body[:5] + ["0.5 abc"] + body[5:]))
    with pytest.raises(AirfoilFileError, match=r"text\.dat, line 7: expected two numbers"):
        read(p)
    p = write(tmp_path, "few.dat", "few\n" + "\n".join(body[:6]))
    with pytest.raises(AirfoilFileError, match="at least 10 points, found 6"):
        read(p)
    dup = body[:8] + [body[7]] + body[8:]
    p = write(tmp_path, "dup.dat", "dup\n" + "\n".join(dup))
    with pytest.raises(AirfoilFileError, match=r"dup\.dat, line 10: duplicate point"):
        read(p)
    order = body[:3] + [body[4], body[3]] + body[5:]
    p = write(tmp_path, "order.dat", "order\n" + "\n".join(order))
    with pytest.raises(AirfoilFileError, match="out of order"):
        read(p)
    with pytest.raises(AirfoilFileError, match="cannot read"):
        read(tmp_path / "missing.dat")
    three = "\n".join(line + " 0.0" for line in body)
    with pytest.raises(AirfoilFileError, match="got 3 values"):
        read(write(tmp_path, "three.dat", three))


def test_self_intersecting_contour_is_refused(tmp_path):
    # a figure-eight: x still runs TE -> LE -> TE but the lower surface crosses the upper one
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, 12)))
    yu = 0.08 * np.sin(np.pi * x) * np.where(x < 0.5, 1, -1)
    xs = np.r_[x[::-1], x[1:]]
    ys = np.r_[yu[::-1], -yu[1:]]
    p = write(
        tmp_path,
        "eight.dat",
        "eight\n" + "\n".join(f"{a} {b}" for a, b in zip(xs, ys, strict=True)),
    )
    with pytest.raises(AirfoilFileError, match="intersects itself"):
        read(p)


def test_cst_partition_of_unity_and_te_gap():
    p = CST(6, 6, te_thickness=0.004)
    v = np.r_[np.full(6, 0.2), np.full(6, -0.1)]
    yu, yl = p.surfaces(v)
    xs = p.stations
    np.testing.assert_allclose(yu[0], 0.2 * np.sqrt(xs) * (1 - xs) + 0.002 * xs, atol=1e-14)
    np.testing.assert_allclose(yl[0], -0.1 * np.sqrt(xs) * (1 - xs) - 0.002 * xs, atol=1e-14)
    a = p.airfoil(v)
    assert a.te_gap == pytest.approx(0.004, abs=1e-14)
    assert a.n_points == 161
    X, Y = p.coordinates(np.vstack([v, 2 * v]))
    assert X.shape == Y.shape == (2, 161)


def test_cst_fits_naca2412_closely():
    target = naca("2412", 200)
    p, v = CST.from_airfoil(target, 8)
    # vertical gap: 0.00252 laid off normal to the camber line, slope -0.04 * 0.6 / 0.36 at the TE
    assert p.te_thickness == pytest.approx(0.00252 * np.cos(np.arctan(0.04 * 0.6 / 0.36)), abs=1e-7)
    fit = p.airfoil(v)
    xs = np.linspace(0.01, 0.99, 99)
    assert np.max(np.abs(fit.thickness(xs) - target.thickness(xs))) < 3e-4
    assert np.max(np.abs(fit.camber(xs) - target.camber(xs))) < 3e-4
    # a lower order fits worse: the fit really uses its coefficients
    p3, v3 = CST.from_airfoil(target, 3)
    err3 = np.max(np.abs(p3.airfoil(v3).thickness(xs) - target.thickness(xs)))
    assert err3 > 3 * np.max(np.abs(fit.thickness(xs) - target.thickness(xs)))


def test_hicks_henne_bumps():
    base = naca("0012", 120)
    h = HicksHenne(base, 4, 3, width=3.0)
    assert h.n_vars == 7
    a0 = h.airfoil(np.zeros(7))
    np.testing.assert_allclose(a0.y, base.normalize().y, atol=1e-12)
    v = np.zeros(7)
    v[1] = 0.01  # second upper bump, peak at h = (1 - cos(2 pi / 5)) / 2
    a1 = h.airfoil(v)
    dy = a1.y - a0.y
    peak = 0.5 * (1 - np.cos(2 * np.pi / 5))
    assert a1.x[np.argmax(dy)] == pytest.approx(peak, abs=0.03)
    assert dy.max() == pytest.approx(0.01, abs=2e-4)
    i = base.le_index
    assert np.all(dy[i:] == 0) and dy[0] == pytest.approx(0, abs=1e-12)
    fitted = h.fit(a1)
    np.testing.assert_allclose(fitted, v, atol=1e-6)


def test_parse_spec():
    start = naca("0012")
    p, v = parse_spec("cst:8", start)
    assert p.n_vars == 16 and v.size == 16
    p, v = parse_spec("hh:5", start)
    assert p.n_vars == 10 and not v.any()
    for bad in ("bspline:4", "cst:x", "cst:1", "cst:99"):
        with pytest.raises(InputError):
            parse_spec(bad, start)


def test_parameterizations_name_their_variables():
    param, v = parse_spec("cst:4", naca("2412"))
    p = param.parameters(v)
    assert p.names == tuple(f"cst_{s}_{i}" for s in ("upper", "lower") for i in range(4))
    np.testing.assert_array_equal(p.values(), v)
    first = p["cst_upper_0"]
    assert first.free and first.units == "chord" and first.scale == CST.SCALE
    assert first.lower == -np.inf and first.upper == np.inf  # the design is unbounded
    assert np.all(param.parameters().values() == 0.0)
    hh, x0 = parse_spec("hh:3", naca("0012"))
    names = hh.parameters(x0).names
    assert names[0] == "hh_upper_0" and names[-1] == "hh_lower_2" and len(names) == hh.n_vars
    with pytest.raises(InputError, match="8 values"):
        param.parameters(np.zeros(3))


# ----------------------------------------------------------------------------- issue 14
def _crossings_by_all_pairs(x, y):
    """The reference answer of `self_intersections`: every pair tested (O(n^2))."""
    p = np.column_stack([x, y])
    a, b = p[:-1], p[1:]
    m = len(a)
    out = []
    for i in range(m):
        for j in range(i + 2, m):
            if i == 0 and j == m - 1:
                continue

            def side(k, q):
                d = b[k] - a[k]
                return d[0] * (q[1] - a[k][1]) - d[1] * (q[0] - a[k][0])

            if side(i, a[j]) * side(i, b[j]) < 0 and side(j, a[i]) * side(j, b[i]) < 0:
                out.append((i, j))
    return out


def test_intersection_sweep_gives_the_pairs_of_the_all_pairs_test(monkeypatch):
    from aerolab.airfoil import geometry

    rng = np.random.default_rng(7)
    for chunk in (1 << 20, 5, 1):  # the chunking of the candidate pairs changes nothing
        monkeypatch.setattr(geometry, "_SWEEP_CHUNK", chunk)
        for trial in range(60):
            n = int(rng.integers(2, 40))
            x, y = rng.random(n), rng.random(n)
            if trial % 3 == 0:  # shared coordinates: touching, collinear and repeated ends
                x, y = np.round(x * 4) / 4, np.round(y * 4) / 4
            assert geometry.self_intersections(x, y) == _crossings_by_all_pairs(x, y)


def _figure_eight(n):
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, n)))
    yu = 0.08 * np.sin(np.pi * x) * np.where(x < 0.5, 1, -1)
    return np.r_[x[::-1], x[1:]], np.r_[yu[::-1], -yu[1:]]


def _as_file(tmp_path, name, x, y, head="foil"):
    body = "\n".join(f"{a:.12f} {b:.12f}" for a, b in zip(x, y, strict=True))
    return write(tmp_path, name, f"{head}\n{body}\n")


def test_a_10001_point_file_reads_fast_in_little_memory(tmp_path):
    import time
    import tracemalloc

    a = naca("2412", 10000)
    path = _as_file(tmp_path, "big.dat", a.x, a.y)
    tracemalloc.start()
    t0 = time.perf_counter()
    b = read(path)
    wall = time.perf_counter() - t0
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert b.n_points == 10001
    assert peak < 100e6  # the all-pairs test took 3.2 GB
    assert wall < 20.0  # about 0.2 s on a quiet machine
    # a self-crossing contour of as many points is still refused
    x, y = _figure_eight(5001)
    with pytest.raises(AirfoilFileError, match="intersects itself"):
        read(_as_file(tmp_path, "eight.dat", x, y))


def test_points_and_bytes_are_bounded(tmp_path, monkeypatch):
    from aerolab.airfoil import files

    a = naca("0012", 40)
    path = _as_file(tmp_path, "a.dat", a.x, a.y)
    monkeypatch.setattr(files, "MAX_POINTS", 30)
    with pytest.raises(AirfoilFileError, match=r"a\.dat, line 32: more than 30 points"):
        read(path)
    monkeypatch.setattr(files, "MAX_BYTES", 100)
    with pytest.raises(AirfoilFileError, match="at most 100 bytes"):
        read(path)


def test_unreadable_files_are_one_error_naming_the_file(tmp_path):
    body = _lines(naca("0012", 20))
    cases = {
        "latin.dat": ("caf\xe9 foil\n" + body).encode("latin-1"),
        "binary.dat": b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR",
        "empty.dat": b"",
        "blank.dat": b"\n   \n\t\n\n",
    }
    expect = {
        "latin.dat": r"latin\.dat, line 1: not UTF-8 text \(byte 0xe9\)",
        "binary.dat": r"binary\.dat: not a text file",
        "empty.dat": r"empty\.dat: the file is empty",
        "blank.dat": r"blank\.dat: the file holds only blank lines",
    }
    for name, data in cases.items():
        (tmp_path / name).write_bytes(data)
        with pytest.raises(AirfoilFileError, match=expect[name]):
            read(tmp_path / name)
    (tmp_path / "folder.dat").mkdir()
    with pytest.raises(AirfoilFileError, match=r"folder\.dat: is a directory"):
        read(tmp_path / "folder.dat")
    with pytest.raises(AirfoilFileError, match=r"missing\.dat: cannot read"):
        read(tmp_path / "missing.dat")
    # a byte-order mark is no name line: the first point is kept
    (tmp_path / "bom.dat").write_bytes(b"\xef\xbb\xbf" + body.encode())
    assert read(tmp_path / "bom.dat").n_points == 21


def test_zero_thickness_and_touching_contours_are_refused(tmp_path):
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, 41)))
    camber = 0.02 / 0.16 * (0.8 * x - x**2)  # a cambered line: both surfaces on it
    with pytest.raises(AirfoilFileError, match="no thickness"):
        read(_as_file(tmp_path, "line.dat", np.r_[x[::-1], x[1:]], np.r_[camber[::-1], camber[1:]]))
    flat = np.zeros(81)
    with pytest.raises(AirfoilFileError, match="no thickness"):
        read(_as_file(tmp_path, "flat.dat", np.r_[x[::-1], x[1:]], flat))
    # NACA 0012 pinched: one upper point on the lower surface at mid chord
    a = naca("0012", 80)
    xu, yu = a.upper()
    xl, yl = a.lower()
    k = int(np.argmin(np.abs(xu - 0.5)))
    yu[k] = np.interp(xu[k], xl, yl)
    path = _as_file(tmp_path, "pinch.dat", np.r_[xu[::-1], xl[1:]], np.r_[yu[::-1], yl[1:]])
    with pytest.raises(AirfoilFileError, match=r"pinch\.dat, line \d+: the upper and lower "):
        read(path)
    # thin but whole sections, and closed trailing edges, still read
    assert read(naca("0001", 160).to_file(tmp_path / "thin.dat")).n_points == 161
    assert read(naca("2412", 400, closed_te=True).to_file(tmp_path / "closed.dat")).te_gap == 0


def test_a_pressure_distribution_is_no_airfoil(tmp_path):
    from aerolab.airfoil.inverse import TargetCp

    path = TargetCp.from_airfoil(naca("2412"), 4.0).to_file(tmp_path / "cp.dat")
    with pytest.raises(AirfoilFileError, match=r"cp\.dat: .*looks like a pressure distribution"):
        read(path)


def test_shape_error_measures_the_largest_distance_between_contours():
    from aerolab.airfoil.geometry import shape_error

    # the same section at two resolutions: the chord spline's own error only
    assert shape_error(naca("2412"), naca("2412", n_panels=320)) < 2e-5
    # NACA 0012 against 0015: half of the 3 % thickness difference, at the thickest point
    assert shape_error(naca("0012"), naca("0015")) == pytest.approx(0.015, abs=2e-4)
    # 2 % camber at 40 % chord on the same thickness
    assert shape_error(naca("2412"), naca("0012")) == pytest.approx(0.02, abs=5e-4)


# ----------------------------------------------------------------- batched leading-edge search
def _arc_nose(n: int, t0: float, tm: float = 1.2) -> Airfoil:
    """A nose that is an arc about the trailing edge (|P - TE| = 1 for |theta| < t0): the
    distance has no strict maximum there, Newton meets no maximum, the bracketing search runs."""
    th = np.linspace(tm, -tm, n)
    u = np.clip((np.abs(th) - t0) / (tm - t0), 0, 1)
    r = 1 - u**2 * (3 - 2 * u)
    return Airfoil(1 - r * np.cos(th), r * np.sin(th), f"arc nose {n}")


def _le_sections(n_panels: int) -> list[Airfoil]:
    """Varied sections with ``n_panels`` panels: symmetric, cambered, thick, 5-digit, reflexed,
    open and closed trailing edge, CST designs, rotated, moved, scaled, uniform nodes."""
    codes = ("0012", "2412", "4415", "6409", "0030", "4430", "23012", "23112", "44021")
    out = [naca(c, n_panels) for c in codes]
    out += [naca(c, n_panels, closed_te=True) for c in ("0012", "2412", "23015")]
    p, v = CST.from_airfoil(naca("0012", n_panels), 8)
    rng = np.random.default_rng(7)
    X, Y = p.coordinates(v + 0.05 * rng.standard_normal((4, v.size)))
    cst = [Airfoil(x, y, f"CST {k}") for k, (x, y) in enumerate(zip(X, Y, strict=True))]
    out += [a.repanel(n_panels) for a in cst]
    base = naca("2412", n_panels)
    out += [base.rotate(a) for a in (10.0, -30.0, 90.0, 170.0)] + [base.reversed()]
    out += [Airfoil(3.0 * base.x - 7.0, 3.0 * base.y + 2.0, "moved"), base.scale(1e-3)]
    out += [naca("4415", 40).repanel(n_panels, spacing="uniform")]
    return out


@pytest.mark.parametrize("n_panels", [16, 100, 160])
def test_batched_leading_edges_equal_the_per_airfoil_search(n_panels):
    from aerolab.airfoil.geometry import leading_edge_arrays

    foils = _le_sections(n_panels)
    X, Y = np.stack([a.x for a in foils]), np.stack([a.y for a in foils])
    arc, point = leading_edge_arrays(X, Y)
    for a, s, p in zip(foils, arc, point, strict=True):
        ref = Airfoil(a.x, a.y)  # a fresh object: its own spline and Newton search
        size = np.ptp(a.x) + np.ptp(a.y)
        assert abs(s - ref.le_arc) <= 1e-12 * ref.arc_length[-1], a.name
        np.testing.assert_allclose(p, ref.le_point, rtol=0, atol=1e-12 * size, err_msg=a.name)
    # NACA 0012: the leading edge at the origin, the nose node
    k = [a.name for a in foils].index("NACA 0012")
    np.testing.assert_allclose(point[k], [0.0, 0.0], atol=1e-12)


def test_batched_leading_edges_with_the_bracketing_fallback_in_the_batch():
    from aerolab.airfoil import geometry
    from aerolab.airfoil.geometry import leading_edge_arrays

    calls = []
    search = geometry._le_search

    def spy(*args):
        calls.append(1)
        return search(*args)

    noses = [_arc_nose(101, 0.5), _arc_nose(101, 0.3)]
    sections = [naca("2412", 100), naca("0012", 100).rotate(20.0), *noses]
    X, Y = np.stack([a.x for a in sections]), np.stack([a.y for a in sections])
    geometry._le_search = spy
    try:
        arc, point = leading_edge_arrays(X, Y)
    finally:
        geometry._le_search = search
    assert len(calls) == 2  # the two arc noses, not the sections
    for a, s, p in zip(sections, arc, point, strict=True):
        ref = Airfoil(a.x, a.y)
        assert abs(s - ref.le_arc) <= 1e-12 * ref.arc_length[-1]
        np.testing.assert_allclose(p, ref.le_point, atol=1e-12)


def test_spline_coefficients_are_scipys_cubic_spline():
    from scipy.interpolate import CubicSpline

    from aerolab.airfoil.geometry import spline_coefficients

    rng = np.random.default_rng(3)
    S = np.cumsum(rng.uniform(0.01, 1.0, (5, 12)), axis=1)
    V = rng.standard_normal((3, 5, 12))
    C = spline_coefficients(S, V)
    assert C.shape == (4, 3, 5, 11)
    for row in range(5):
        ref = CubicSpline(S[row], V[:, row].T).c  # (4, 11, 3)
        np.testing.assert_allclose(C[:, :, row], ref.transpose(0, 2, 1), rtol=1e-12, atol=1e-12)


def test_leading_edges_keep_what_they_find_and_group_node_counts(monkeypatch):
    from aerolab.airfoil import geometry
    from aerolab.airfoil.geometry import leading_edges

    foils = [naca("2412", 60), naca("0012", 100), naca("4415", 60).rotate(5.0)]
    fresh = [Airfoil(a.x, a.y, a.name) for a in foils]
    points = leading_edges(fresh)
    for a, f, p in zip(foils, fresh, points, strict=True):
        assert "_splines" not in f.__dict__  # no per-airfoil spline was built
        np.testing.assert_allclose(f.le_point, p, atol=0)
        assert abs(f.le_arc - a.le_arc) <= 1e-12 and np.allclose(p, a.le_point, atol=1e-12)
        assert "_splines" not in f.__dict__  # both kept on the airfoil
    np.testing.assert_allclose(leading_edges(fresh), points, atol=0)  # from the cache
    monkeypatch.setattr(geometry, "LE_BATCH_NODES", 130)  # two airfoils of 61 nodes a batch
    again = [Airfoil(a.x, a.y) for a in foils + foils]
    np.testing.assert_array_equal(leading_edges(again), np.vstack([points, points]))
    known = Airfoil(foils[0].x, foils[0].y)
    arc = known.le_arc  # found on its own spline: kept as it is
    np.testing.assert_array_equal(leading_edges([known, fresh[2]]), [known.le_point, points[2]])
    assert known.le_arc == arc
    x, y = foils[0].x.copy(), foils[0].y.copy()
    x[7], y[7] = x[6], y[6]
    with pytest.raises(InputError, match="'bad'.*consecutive nodes coincide"):
        leading_edges([foils[1], Airfoil(x, y, "bad")])
