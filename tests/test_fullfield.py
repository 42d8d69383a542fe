"""Full-field node maps read into sensors (holocrack.fullfield, ``holocrack import``): a map in
per cent with tensor shear reads to the same sensors as the absolute, engineering one; the
conventions are detected or refused; bad files are named with line and field."""

from __future__ import annotations

import numpy as np
import pytest

from holocrack.cli import main
from holocrack.fullfield import read_node_map, select
from holocrack.io import read_sensors

#: A 12 x 12 node map in mm (the plate's corner at the origin, L = 50 mm) of a made-up field.
L_MM = 50.0
_X = np.linspace(2.0, 98.0, 12)
X, Y = (a.ravel() for a in np.meshgrid(_X, _X))
EPS = np.c_[1e-3 + 1e-5 * X, -3e-4 + 2e-6 * Y, 4e-5 * np.sin(X / 10)]  # absolute, engineering


def _write(path, header: str, rows: np.ndarray, sep: str, comments: str = "") -> None:
    lines = [comments + header] + [sep.join(repr(float(v)) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def maps(tmp_path):
    plain = tmp_path / "abs.csv"
    _write(plain, "x,y,eps_xx,eps_yy,gamma_xy", np.c_[X, Y, EPS], ",")
    dic = tmp_path / "dic.txt"
    pct = np.c_[X, Y, 100 * EPS[:, 0], 100 * EPS[:, 1], 50 * EPS[:, 2]]  # per cent, tensor
    _write(dic, "X [mm]; Y [mm]; exx [%]; eyy [%]; exy tensor [%]", pct, "; ",
           "# exported by a DIC code\n# lengths in mm\n# ")
    return plain, dic


def test_per_cent_tensor_map_reads_as_the_absolute_engineering_one(maps, tmp_path):
    plain, dic = maps
    a = read_node_map(plain, origin=(L_MM, L_MM), scale=L_MM)
    b = read_node_map(dic, origin=(L_MM, L_MM), scale=L_MM)
    np.testing.assert_allclose(b.strains, EPS, rtol=1e-14, atol=0)
    np.testing.assert_allclose(a.strains, EPS, rtol=0, atol=0)
    np.testing.assert_array_equal(a.z, b.z)
    assert a.z[0] == pytest.approx(-0.96 - 0.96j)
    assert b.conventions["strain unit"].startswith("percent (detected")
    assert b.conventions["shear"].startswith("tensor (detected")
    assert a.conventions["shear"].startswith("engineering (detected")
    assert b.conventions["separator"] == "';'" and b.conventions["header"].startswith("line 3")
    for src, out in ((plain, "a.csv"), (dic, "b.csv")):
        assert main(["import", str(src), "--out", str(tmp_path / out), "--origin", "50,50",
                     "--scale", "50", "--grid", "4", "4"]) == 0
    sa, sb = read_sensors(tmp_path / "a.csv"), read_sensors(tmp_path / "b.csv")
    assert sa.n == 16
    np.testing.assert_array_equal(sa.z, sb.z)
    np.testing.assert_allclose(sb.strains, sa.strains, rtol=1e-14)


def test_selection_grid_points_every_and_min_distance(maps):
    nodes = read_node_map(maps[0], origin=(L_MM, L_MM), scale=L_MM)
    grid = select(nodes, grid=(3, 3))
    centres = np.array([-0.64, 0.0, 0.64])  # the cells' centres over the map's extent +-0.96
    targets = (centres[None, :] + 1j * centres[:, None]).ravel()
    assert grid.n == 9  # each sensor a node nearest to its cell's centre (ties either way)
    for t, z in zip(targets, grid.z):
        assert abs(z - t) == pytest.approx(np.min(np.abs(nodes.z - t)), abs=1e-15)
    one = select(nodes, points=np.array([0.3 + 0.3j]))
    k = int(np.argmin(np.abs(nodes.z - (0.3 + 0.3j))))
    assert one.n == 1 and one.z[0] == nodes.z[k] and np.array_equal(one.strains[0], nodes.strains[k])
    thinned = select(nodes, every=1, min_distance=0.5)
    d = np.abs(thinned.z[:, None] - thinned.z[None, :]) + np.eye(thinned.n) * 9
    assert d.min() >= 0.5 and 4 <= thinned.n < nodes.n
    assert select(nodes, every=5).n == len(range(0, nodes.n, 5))
    with pytest.raises(ValueError, match="nearest node is .* away"):
        select(nodes, points=np.array([3.0 + 0j]))
    with pytest.raises(ValueError, match="exactly one of"):
        select(nodes, grid=(2, 2), every=3)


def test_bad_maps_are_named_with_line_and_field(maps, tmp_path, capsys):
    plain, dic = maps
    amb = tmp_path / "amb.txt"
    amb.write_text(dic.read_text().replace("exy tensor", "exy"))
    with pytest.raises(ValueError, match=r"line 3: the shear column 'exy \[%\]' does not say"):
        read_node_map(amb)
    assert read_node_map(amb, shear="tensor").strains[0, 2] == pytest.approx(EPS[0, 2], rel=1e-14)
    bad = tmp_path / "bad.txt"
    lines = dic.read_text().splitlines()
    lines[7] = lines[7].rsplit(";", 1)[0] + "; abc"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"bad.txt, line 8, field exy tensor \[%\]: 'abc' is not"):
        read_node_map(bad)
    big = tmp_path / "big.csv"  # per-cent values without a unit in the header
    _write(big, "x,y,exx,eyy,gamma_xy", np.c_[X, Y, 100 * EPS], ",")
    with pytest.raises(ValueError, match="not plausible as absolute strain"):
        read_node_map(big)
    assert read_node_map(big, strain_unit="percent").strains == pytest.approx(EPS, rel=1e-14)
    short = tmp_path / "short.csv"
    short.write_text("x,y,eps_xx,eps_yy\n1,2,3,4\n")
    with pytest.raises(ValueError, match="line 1: no column for shear"):
        read_node_map(short)
    with pytest.raises(ValueError, match="columns: unknown column 'zz'"):
        read_node_map(plain, columns={"zz": "x"})
    assert main(["import", str(bad), "--out", str(tmp_path / "s.csv"), "--every", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.txt, line 8" in err and "Traceback" not in err
    assert main(["import", str(plain), "--out", str(tmp_path / "s.txt"), "--every", "2"]) == 2
    assert "--out" in capsys.readouterr().err


def _full_map(n_side: int = 70, noise: float = 0.01):
    """Experiment I's plate and crack seen at the nodes of an ``n_side`` square grid (the
    Trefftz model's strains with the noise of eq. (19)), nodes on the crack line left out."""
    import holocrack as hc
    from holocrack.trefftz import TrefftzModel

    ex = hc.experiment(1, load_data=False)
    g = np.linspace(-0.95, 0.95, n_side)
    z = (g[None, :] + 1j * g[:, None]).ravel()
    z = z[ex.crack.distance(z) > 0.02]
    clean = TrefftzModel(ex.problem).evaluate([ex.crack], points=z, outputs=("strains",)).strains[0]
    measured = hc.add_noise(clean, noise, np.random.default_rng(3))
    return ex, hc.Sensors(z, measured)


def test_a_thinned_map_gives_the_full_map_s_crack_within_its_uncertainty():
    """4,800 nodes thinned to 100: the crack refined on all of them lies within the 95 % region
    of the one refined on the 100 (whose spread is several times the full map's); thinning
    keeps each node's own value."""
    from dataclasses import replace

    from holocrack.fullfield import thin
    from holocrack.refine import refine
    from holocrack.trefftz import TrefftzModel

    ex, full = _full_map()
    few = thin(full, 100)
    assert few.n <= 100 and few.n >= 90 and full.n > 4000
    idx = [int(np.argmin(np.abs(full.z - z))) for z in few.z]
    np.testing.assert_array_equal(few.strains, full.strains[idx])
    fits = {}
    for name, s in (("full", full), ("few", few)):
        p = replace(ex.problem, sensors=s)
        fits[name] = refine(p, s.strains, ex.crack, TrefftzModel(p), noise=0.01)
    a, b = (fits[k].crack.as_array() for k in ("full", "few"))
    inv = np.linalg.inv(fits["few"].uncertainty.cov)
    assert (a - b) @ inv @ (a - b) <= 9.49
    spread = {k: np.sqrt(np.trace(fits[k].uncertainty.cov)) for k in fits}
    assert spread["full"] < spread["few"] / 3


def test_detect_thins_a_full_map_and_says_so(tmp_path, capsys):
    import json

    from holocrack.io import write_sensors

    ex, full = _full_map(40)
    write_sensors(tmp_path / "map.csv", full)
    (tmp_path / "p.json").write_text('{"plate": {"L": 1.0}, "material": {"lam": 1.0, "mu": 1.0}, '
                                     '"load": {"traction": 1.0}}')
    rc = main(["detect", "--data", str(tmp_path / "map.csv"), "--problem", str(tmp_path / "p.json"),
               "--max-generations", "0", "--max-sensors", "64", "--json"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert (f"holocrack detect: note: {tmp_path / 'map.csv'} has {full.n} sensors; the detection "
            f"uses 64 of them, spread over the map (--max-sensors 64)") in err
    assert json.loads(out)["adequacy"]["dof"] == 3 * 64 - 4
    with pytest.raises(ValueError, match="thin: n must be an integer of at least 4 sensors"):
        from holocrack.fullfield import thin

        thin(full, 3)
