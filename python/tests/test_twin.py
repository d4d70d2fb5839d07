"""The twin from Python: a Python PD against the Rust PD, results, run directories,
sweeps, and bad input."""

import csv
import json

import numpy as np
import pytest

import slider_twin as st


def python_pd(scenario):
    """The PD baseline of the README (`tau = -Kp e - Kd ed` per world axis, gains from a
    second-order design for the unloaded platform: Kp = M wn^2, Kd = 2 zeta wn M with
    M = [m, m, Izz]), written here from the scenario's values."""
    m = scenario.get("platform.mass_kg")
    izz = scenario.get("platform.izz_kgm2")
    wn = np.array(scenario.get("pd.natural_frequency_radps"))
    zeta = np.array(scenario.get("pd.damping_ratio"))
    inertia = np.array([m, m, izz])
    kp = inertia * wn**2
    kd = 2.0 * zeta * wn * inertia

    def controller(e, ed, bounds, measured, t):
        assert e.shape == (3,) and ed.shape == (3,)
        assert bounds.shape == (2, 3) and measured.shape == (6,)
        return -kp * e - kd * ed

    return controller


def assert_same_columns(a, b, tol):
    assert list(a) == list(b) == st.columns()
    for c in a:
        if a[c].dtype.kind == "U":
            assert list(a[c]) == list(b[c]), c
        else:
            np.testing.assert_allclose(a[c], b[c], rtol=0, atol=tol, equal_nan=True, err_msg=c)


def test_a_pd_in_python_reproduces_the_rust_pd_on_every_logged_column(hold):
    rust = st.Twin(hold, "pd").run()
    py = st.Twin(hold, python_pd(hold)).run()
    assert rust.ticks == py.ticks == hold.n_ticks == 200
    a, b = rust.results(as_frame=False), py.results(as_frame=False)
    assert_same_columns(a, b, 1e-9)
    # the run moved: from 0.60 m of error towards the centre
    assert abs(a["e_x_m"][0]) > 0.4 and abs(a["e_x_m"][-1]) < 0.1
    ma, mb = rust.metrics(), py.metrics()
    assert ma["controller"] == "pd" and mb["controller"] == "python"
    for k, v in ma.items():
        if isinstance(v, float):
            assert v == pytest.approx(mb[k], abs=1e-9), k


def test_the_run_directory_is_the_binary_s(hold, tmp_path):
    t = st.Twin(hold, "pd").run()
    t.write(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log.csv", "metrics.json", "scenario.toml"]
    with open(tmp_path / "log.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == st.columns()
    assert len(rows) == 1 + hold.n_ticks
    r = t.results(as_frame=False)
    # every number read back equals the array (the log writes shortest round-trip digits)
    for j, c in enumerate(rows[0]):
        col = [row[j] for row in rows[1:]]
        if r[c].dtype.kind == "U":
            assert col == list(r[c])
        else:
            back = np.array([float(x) if x else np.nan for x in col])
            np.testing.assert_array_equal(back, r[c], err_msg=c)
    assert json.loads((tmp_path / "metrics.json").read_text()) == t.metrics()
    # scenario.toml is a scenario again, the same one
    again = st.Scenario.load(str(tmp_path / "scenario.toml"))
    assert again.toml == hold.edit({"controller": "pd"}).toml


def test_edits_by_dotted_keys_as_sweeps_write_them(hold):
    e = hold.edit({"pd.damping_ratio": [0.5, 0.5, 0.5], "initial.pose[0]": 0.1})
    assert e.get("pd.damping_ratio") == [0.5, 0.5, 0.5]
    assert e.get("initial.pose") [0] == 0.1
    assert hold.get("pd.damping_ratio") == [1.0, 1.0, 1.0]  # unchanged
    # the first row starts at the edited pose
    row = st.Twin(e, "pd").step()
    assert row["x_m"] == 0.1


def test_an_unknown_key_or_a_refused_value_names_the_key(hold):
    with pytest.raises(st.ScenarioError, match="natural_frequncy"):
        hold.edit({"pd.natural_frequncy": [1.0, 1.0, 1.0]})
    with pytest.raises(st.ScenarioError, match=r"pd\.damping_ratio\[1\]"):
        hold.edit({"pd.damping_ratio": [1.0, -2.0, 1.0]})
    with pytest.raises(st.ScenarioError, match="duration_s"):
        hold.edit({"duration_s": float("nan")})
    with pytest.raises(KeyError, match="pd.nothing"):
        hold.get("pd.nothing")
    with pytest.raises(st.ScenarioError, match="no_such.toml"):
        st.Scenario.load("no_such.toml")


def test_a_callable_that_fails_raises_and_leaves_the_twin_usable(hold):
    pd = python_pd(hold)
    failures = {"raise": 3, "shape": 5, "nan": 7}
    calls = {"n": 0}

    def flaky(e, ed, bounds, measured, t):
        calls["n"] += 1
        n = calls["n"]
        if n == failures["raise"]:
            raise ZeroDivisionError("flaky controller")
        if n == failures["shape"]:
            return np.zeros(2)
        if n == failures["nan"]:
            return np.array([0.0, np.nan, 0.0])
        return pd(e, ed, bounds, measured, t)

    t = st.Twin(hold, flaky)
    rows = []
    with pytest.raises(ZeroDivisionError, match="flaky controller") as ex:
        while True:
            rows.append(t.step())
    assert "retries the tick" in " ".join(getattr(ex.value, "__notes__", []))
    assert t.ticks == 2
    t.step()  # the retry of tick 2 (call 4)
    with pytest.raises(ValueError, match=r"shape \(2,\), expected \(3,\)"):
        t.step()
    assert t.ticks == 3
    t.step()
    with pytest.raises(ValueError, match=r"\[1\] is NaN"):
        t.step()
    assert t.ticks == 4
    t.run()
    # the failed calls changed nothing: the same run as a PD that never failed
    clean = st.Twin(hold, pd).run()
    assert_same_columns(t.results(as_frame=False), clean.results(as_frame=False), 0.0)


def test_a_controller_that_is_not_one(hold):
    with pytest.raises(ValueError, match="unknown controller `lqr`"):
        st.Twin(hold, "lqr")
    with pytest.raises(TypeError, match="callable"):
        st.Twin(hold, 42)


def test_a_commanded_twin_refuses_a_wrong_shape_or_nan_and_goes_on(hold):
    t = st.Twin(hold, "wrench")
    with pytest.raises(ValueError, match=r"shape \(2, 3\), expected \(3,\)"):
        t.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"\[2\] is NaN"):
        t.step([0.0, 0.0, np.nan])
    assert t.ticks == 0
    row = t.step([0.3, -0.2, 0.01])
    assert (row["tau_x_n"], row["tau_y_n"], row["tau_theta_nm"]) == (0.3, -0.2, 0.01)


def test_sweeps_from_python_return_the_sweep_table(tmp_path, hold):
    hold = hold.edit({"metrics.peak_after_s": 0.0})
    base = tmp_path / "base.toml"
    base.write_text(hold.toml)
    spec = tmp_path / "tiny.toml"
    spec.write_text(
        'name = "tiny"\nscenario = "base.toml"\nseed = 1\n\n'
        '[[parameters]]\nkey = "controller"\nvalues = ["pd", "asmc"]\n\n'
        '[[parameters]]\nkey = "duration_s"\nvalues = [2.0, 3.0]\n'
    )
    table = st.sweep(spec, threads=2, out=tmp_path / "out", as_frame=False)
    assert (tmp_path / "out" / "sweep.csv").is_file()
    assert list(table["case"]) == [0, 1, 2, 3]
    assert list(table["controller"]) == ["pd", "pd", "asmc", "asmc"]
    assert list(table["duration_s"]) == [2.0, 3.0, 2.0, 3.0]
    assert list(table["ticks"]) == [20, 30, 20, 30]
    assert table["seed"].dtype == np.uint64 or table["seed"].dtype == np.int64
    # each row's metrics are those of the same case (its seed) run alone
    for i in range(4):
        case = hold.edit(
            {"duration_s": float(table["duration_s"][i]), "seed": int(table["seed"][i])}
        )
        m = st.Twin(case, str(table["controller"][i])).run().metrics()
        assert table["rms_x_m"][i] == m["rms"]["x"]
        assert table["peak_theta_rad"][i] == m["peak"]["theta"]
        assert table["delta_v_mps"][i] == m["delta_v_mps"]


def test_release_from_python_opens_the_latch_and_is_recorded(tmp_path):
    # dock-carry: the box is captured near 30 s and locked 0.2 s later (latch_time_s of
    # assets/platform/slider_dock.toml); released by hand at 50 s, before its scheduled
    # release at 70 s, it leaves the Slider: the Slider's mass drops by the box's 0.7 kg.
    from conftest import REPO

    s = st.Scenario.load(str(REPO / "assets" / "contact" / "dock_carry.toml")).edit(
        {"duration_s": 75.0}
    )
    t = st.Twin(s, "blf")
    for _ in range(500):
        t.step()
    loaded = t.state()["mass_kg"]
    with pytest.raises(KeyError, match="box"):
        t.release("no_such")
    assert t.release("box") is True
    assert t.release("box") is False  # free now: nothing to open
    t.step()
    free = t.state()["mass_kg"]
    assert abs(loaded - free - 0.7) < 1e-9, (loaded, free)
    t.run()
    t.write(tmp_path)
    inputs = (tmp_path / "inputs.csv").read_text()
    assert "release" in inputs, inputs
    with open(tmp_path / "events.csv") as f:
        events = list(csv.DictReader(f))
    released = [e for e in events if e["event"] == "release"]
    # the hand release at 50 s; the second call at 50 s and the scheduled release at
    # 70 s find nothing held
    assert len(released) == 1 and abs(float(released[0]["t_s"]) - 50.0) < 0.11, events
    ignored = [float(e["t_s"]) for e in events if e["event"] == "release_ignored"]
    assert len(ignored) == 2, events
    assert abs(ignored[0] - 50.0) < 0.11 and abs(ignored[1] - 70.0) < 0.11, events
