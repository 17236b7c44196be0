"""pytest suite of the flexid Python package, run by .ci/run against the
built wheel. The CLI comparisons need the `flexid` binary: $FLEXID_BIN, or
`flexid` on PATH."""

import json
import os
import re
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import flexid

ROOT = Path(__file__).resolve().parents[2]


def flexid_bin():
    b = os.environ.get("FLEXID_BIN") or shutil.which("flexid")
    if not b:
        pytest.fail("set FLEXID_BIN to the flexid binary (the CLI comparisons need it)")
    return b


def cli(*args, stdin=None):
    out = subprocess.run(
        [flexid_bin(), *map(str, args)], capture_output=True, text=True, input=stdin
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


@pytest.fixture(scope="module")
def lab_arm():
    return flexid.Model.from_file("lab_arm")


@pytest.fixture(scope="module")
def arm_trace(tmp_path_factory, lab_arm):
    """`flexid simulate --csv` on the distributed beam with noise and
    encoder steps: the trace both the CLI and the package read."""
    d = tmp_path_factory.mktemp("trace")
    csv = d / "trace.csv"
    cli(
        "simulate", "lab_arm", "--payload", "0.1", "--plant", "distributed:5",
        "--damping", "0.01", "--noise-var", "1e-5", "--encoder-step", "7e-5",
        "--seed", "3", "--csv", csv,
    )
    data = np.genfromtxt(csv, delimiter=",", names=True)
    return csv, data


# ---- Model -----------------------------------------------------------------

def test_model_from_file_from_toml_and_shipped_names(lab_arm):
    assert lab_arm.name == "lab_arm"
    assert lab_arm.period == pytest.approx(0.002)
    assert lab_arm.method == "oe"
    path = ROOT / "models" / "lab_arm.toml"
    m = flexid.Model.from_file(path)
    assert m.name == "lab_arm" and m.file.endswith("lab_arm.toml")
    t = flexid.Model.from_toml(path.read_text(), name="mine")
    assert t.file == "mine.toml"
    assert "lab_arm" in repr(lab_arm)


def test_model_errors_name_file_line_column_and_key(tmp_path):
    text = (ROOT / "models" / "lab_arm.toml").read_text()
    bad = text.replace("[beam]", "[beam]\nlength = -1.0", 1)
    with pytest.raises(flexid.ModelError) as e:
        flexid.Model.from_toml(bad, name="bad")
    assert "bad.toml" in str(e.value) and "length" in str(e.value)
    f = tmp_path / "typo.toml"
    f.write_text(text.replace("[beam]", "[beam]\nlenght = 1.0", 1))
    with pytest.raises(flexid.ModelError) as e:
        flexid.Model.from_file(f)
    msg = str(e.value)
    assert "typo.toml" in msg and "lenght" in msg
    assert re.search(r":\d+:\d+", msg), msg  # line:column
    with pytest.raises(flexid.ModelError):
        flexid.Model.from_file(tmp_path / "missing.toml")
    assert issubclass(flexid.ModelError, ValueError)


def test_derive_is_flexid_derive_json(lab_arm):
    d = lab_arm.derive()
    want = json.loads(cli("derive", "lab_arm", "--json"))
    assert set(d) == set(want)

    def same(a, b):
        if isinstance(a, np.ndarray):
            np.testing.assert_array_equal(a, np.asarray(b, dtype=float))
        elif isinstance(a, dict):
            assert set(a) == set(b)
            for k in a:
                same(a[k], b[k])
        elif isinstance(a, list):
            assert len(a) == len(b)
            for x, y in zip(a, b):
                same(x, y)
        else:
            assert a == b

    same(d, want)
    # Numbers as arrays, exact fractions as strings.
    arrays = []
    strings = []

    def walk(v):
        if isinstance(v, np.ndarray):
            arrays.append(v)
        elif isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list):
            for x in v:
                walk(x)
        elif isinstance(v, str) and "/" in v:
            strings.append(v)

    walk(d)
    assert arrays and all(a.dtype == np.float64 for a in arrays)
    assert strings


def test_discretize(lab_arm):
    d = lab_arm.discretize()
    assert d["method"] == "tustin"
    for p in ("n_theta", "n_gamma", "d_theta", "d_gamma"):
        s = d["sections"][p]
        assert isinstance(s, np.ndarray) and s.ndim == 2 and s.shape[1] == 6
    assert d["bank"]["sections"].shape[1] == 6
    z = lab_arm.discretize("zoh")
    assert z["method"] == "zoh"
    allz = np.concatenate([z["sections"][p] for p in z["sections"]])
    alld = np.concatenate([d["sections"][p] for p in d["sections"]])
    assert allz.size and not np.array_equal(allz, alld)
    with pytest.raises(ValueError, match="discretization"):
        lab_arm.discretize("euler")


# ---- simulate --------------------------------------------------------------

def test_simulate_equals_flexid_simulate(lab_arm):
    r = flexid.simulate(lab_arm, 0.08, plant="distributed:5", noise_var=1e-5, seed=2)
    want = json.loads(
        cli("simulate", "lab_arm", "--payload", "0.08", "--plant", "distributed:5",
            "--noise-var", "1e-5", "--seed", "2", "--damping", "0", "--json")
    )
    assert r.report == want
    assert r.converged and abs(r.error_pct) < 2
    n = len(r.t)
    assert n == 1001
    for k in ("theta_m_ref", "theta_m", "theta_t", "gamma_c", "estimate", "std"):
        assert getattr(r, k).shape == (n,)
    assert "estimate_kg" in dir(r)
    with pytest.raises(AttributeError):
        r.no_such_field


def test_simulate_closed_loop_and_f32(lab_arm):
    r = flexid.simulate(lab_arm, 0.1, loop="adaptive", reference="step:1", float="f32")
    assert r.float == "f32" and r.loop == "adaptive" and r.converged
    assert r.overshoot_pct is not None
    for bad, kw in (("plant", {"plant": "rigid"}), ("loop", {"loop": "closed"}),
                    ("reference", {"reference": "sine"}), ("float", {"float": "f16"}),
                    ("estimator", {"estimator": "kalman"})):
        with pytest.raises(ValueError, match=bad):
            flexid.simulate(lab_arm, 0.1, **kw)
    with pytest.raises(ValueError):
        flexid.simulate(lab_arm, -0.1)


# ---- estimate: bit for bit the CLI ----------------------------------------

@pytest.mark.parametrize("float_", ["f64", "f32"])
@pytest.mark.parametrize("method", [None, "lsq", "iv"])
def test_estimate_equals_flexid_estimate_bit_for_bit(lab_arm, arm_trace, float_, method):
    csv, data = arm_trace
    args = ["estimate", "lab_arm", "--trace", csv, "--json"]
    if float_ == "f32":
        args.append("--f32")
    if method:
        args += ["--estimator", method]
    want = json.loads(cli(*args))
    r = flexid.estimate(lab_arm, data["t"], data["theta_m"], data["gamma_c"],
                        estimator=method, float=float_)
    assert r.converged == want["converged"]
    assert r.sample == want["sample"]
    assert np.float64(r.estimate_kg).tobytes() == np.float64(want["estimate_kg"]).tobytes()
    for k in ("engine", "float", "method", "period"):
        assert r.report[k] == want[k]
    # The stateful estimator on the same samples: the same per-sample estimates.
    e = lab_arm.estimator(method, float_)
    out = e.update_many(np.ascontiguousarray(data["theta_m"]), np.ascontiguousarray(data["gamma_c"]))
    np.testing.assert_array_equal(out["estimate"], r.estimate)
    if want["converged"]:
        assert e.status == "converged" and e.converged_sample == want["sample"]
        assert np.float64(e.estimate_kg).tobytes() == np.float64(want["estimate_kg"]).tobytes()


def test_estimator_update_reset_rearm_status(lab_arm, arm_trace):
    _, data = arm_trace
    th, gc = np.ascontiguousarray(data["theta_m"]), np.ascontiguousarray(data["gamma_c"])
    a = lab_arm.estimator()
    steps = [a.update(float(x), float(y)) for x, y in zip(th, gc)]
    b = lab_arm.estimator()
    many = b.update_many(th, gc)
    np.testing.assert_array_equal(many["estimate"], [s["estimate"] for s in steps])
    np.testing.assert_array_equal(many["converged"], [s["converged"] for s in steps])
    assert a.status == "converged" and a.samples == len(th)
    first = next(i for i, s in enumerate(steps) if s["converged"])
    assert steps[first]["converged_sample"] == first
    a.rearm()
    s = a.update(float(th[-1]), float(gc[-1]))
    assert s["rearm"] == "caller" and a.status == "running"
    a.reset()
    assert a.status == "running" and a.samples == 0 and a.estimate_kg is None
    again = a.update_many(th, gc)
    np.testing.assert_array_equal(again["estimate"], many["estimate"])


def test_bad_arrays_raise_clear_exceptions(lab_arm, arm_trace):
    _, data = arm_trace
    t, th, gc = (np.ascontiguousarray(data[k]) for k in ("t", "theta_m", "gamma_c"))
    with pytest.raises(ValueError, match="equally long"):
        flexid.estimate(lab_arm, t, th[:-1], gc)
    bad = gc.copy()
    bad[7] = np.nan
    with pytest.raises(ValueError, match=r"gamma_c\[7\]"):
        flexid.estimate(lab_arm, t, th, bad)
    with pytest.raises(TypeError, match="theta_m.*float64"):
        flexid.estimate(lab_arm, t, th.astype(np.int64), gc)
    with pytest.raises(TypeError, match="t:"):
        flexid.estimate(lab_arm, np.stack([t, t]), th, gc)
    with pytest.raises(TypeError, match="gamma_c"):
        flexid.estimate(lab_arm, t, th, list(gc))
    with pytest.raises(ValueError):
        flexid.estimate(lab_arm, t * 3.0, th, gc)  # the period is not the model's
    e = lab_arm.estimator()
    with pytest.raises(ValueError, match="equally long"):
        e.update_many(th, gc[:5])
    with pytest.raises(TypeError):
        e.update_many(th.astype(np.float32), gc)
    # NaN samples are the runtime's business (rejected, counted), not an error.
    s = e.update(float("nan"), 0.0)
    assert s["accepted"] is False
    with pytest.raises(ValueError, match="estimator"):
        lab_arm.estimator("kalman")


# ---- reproduce -------------------------------------------------------------

def test_reproduce_equals_flexid_reproduce(tmp_path):
    got = flexid.reproduce(["2", "8"], seeds=2)
    want = json.loads(cli("reproduce", "--tables", "2,8", "--seeds", "2", "--json",
                          "--out", tmp_path))
    assert set(got) == {"2", "8"}
    by_name = {t["table"]: t["rows"] for t in want["tables"]}
    assert got["2"] == by_name["2"] and got["8"] == by_name["8"]
    assert all("payload_g" in r for r in got["2"])
    pp = flexid.reproduce(["pp"], seeds=1)["pp"]
    want_pp = json.loads(cli("reproduce", "--tables", "pp", "--seeds", "1", "--json",
                             "--out", tmp_path / "pp"))
    assert len(pp) == 1 and pp[0] == want_pp["tables"][0]["summary"]
    with pytest.raises(ValueError):
        flexid.reproduce(["99"])


# ---- the design cache ------------------------------------------------------

def test_designed_controller_is_cached_like_the_cli(tmp_path):
    # A fresh interpreter per run: the cache is keyed by the extension
    # module, so the second process reads the first one's design back.
    script = (
        "import flexid\n"
        "m = flexid.Model.from_file('lab_arm')\n"
        "r = flexid.simulate(m, 0.1, loop='adaptive', reference='step:1')\n"
        "print(r.estimate_kg, r.converged)\n"
    )

    def run(**env):
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             env=dict(os.environ, **env))
        assert out.returncode == 0, out.stderr
        return out.stdout

    cache = tmp_path / "cache"
    first = run(FLEXID_CACHE_DIR=str(cache))
    entries = sorted(p.name for p in cache.glob("*.json"))
    assert len(entries) == 1 and entries[0].startswith("lab_arm-")
    assert run(FLEXID_CACHE_DIR=str(cache)) == first
    assert sorted(p.name for p in cache.glob("*.json")) == entries
    off = tmp_path / "off"
    assert run(FLEXID_CACHE_DIR=str(off), FLEXID_CACHE="off") == first
    assert not off.exists()


# ---- threads ---------------------------------------------------------------

def test_threads_give_the_same_numbers(lab_arm):
    results = [None] * 4

    def work(i):
        results[i] = flexid.simulate(lab_arm, 0.05 + 0.02 * (i % 2), plant="distributed:5",
                                     noise_var=1e-5, seed=i % 2).report

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert results[0] == results[2] and results[1] == results[3]
    assert results[0] != results[1]


# ---- the README's example --------------------------------------------------

def test_readme_example_runs(tmp_path):
    text = (ROOT / "README.md").read_text()
    m = re.search(r"## From Python.*?```python\n(.*?)```", text, re.S)
    assert m, "README has no Python example"
    code = m.group(1)
    pytest.importorskip("matplotlib")
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "flexid_example.png").exists()
