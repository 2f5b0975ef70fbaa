"""fdsusp.post.average and the sweep's period plan, against synthetic series with a known mean,
amplitude, decay and period."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad

from fdsusp.app import cases
from fdsusp.post.average import (
    find_period,
    main,
    period_means,
    relative_changes,
    steady,
    summary,
    window,
)
from fdsusp.run.output import COLUMNS

# y(s) = M + A e^(-s/TAU) + B sin(2 pi s / T + PH): a decaying start-up under a steady
# oscillation of period T
M, A, TAU, B, T, PH = 1.3, -0.4, 2.5, 0.07, 1.0, 0.3
DT = 0.01


def synthetic(s, m=M, a=A, tau=TAU, b=B, period=T):
    return m + a * np.exp(-s / tau) + b * np.sin(2 * np.pi * s / period + PH)


def exact_mean(k, m=M, a=A, tau=TAU, period=T):
    """Mean of synthetic() over [k T, (k + 1) T]: the sine integrates to zero."""
    return m + a * tau * (np.exp(-k * period / tau) - np.exp(-(k + 1) * period / tau)) / period


def test_period_means_known_mean_amplitude_decay():
    s = DT * np.arange(int(round(20 / DT)) + 1)
    p = period_means(s, synthetic(s), T)
    assert len(p) == 20 and np.allclose(p.start, np.arange(20))
    k = np.arange(20)
    assert np.abs(p.mean - exact_mean(k)).max() < 2e-6         # trapezoid error O(DT^2)
    # late periods: min and max are the mean -+ the amplitude (the decay is gone)
    assert p.max[-1] - p.mean[-1] == pytest.approx(B, abs=1e-3)
    assert p.mean[-1] - p.min[-1] == pytest.approx(B, abs=1e-3)
    # the successive changes fall at the decay rate e^(-T/tau)
    d = relative_changes(p.mean)
    assert d[12] / d[11] == pytest.approx(math.exp(-T / TAU), rel=1e-3)


def test_period_ends_between_rows_exact_for_linear():
    """A start off the rows: the ends are interpolated, so a linear series averages
    exactly; rows unevenly spaced too."""
    rng = np.random.default_rng(1)
    s = np.sort(np.concatenate([[0.0, 5.0], rng.uniform(0, 5, 300)]))
    y = 0.7 - 0.3 * s
    p = period_means(s, y, 0.9, start=0.37)
    assert len(p) == 5
    assert np.allclose(p.mean, 0.7 - 0.3 * (0.37 + 0.9 * (np.arange(5) + 0.5)), atol=1e-13)
    assert np.allclose(p.max, 0.7 - 0.3 * (0.37 + 0.9 * np.arange(5)), atol=1e-13)


def test_period_means_refuse():
    s = np.linspace(0, 2, 21)
    with pytest.raises(ValueError, match="period = 0"):
        period_means(s, s, 0.0)
    with pytest.raises(ValueError, match="increasing"):
        period_means(s[::-1], s, 1.0)
    with pytest.raises(ValueError, match="start = 3"):
        period_means(s, s, 1.0, start=3.0)
    assert len(period_means(s, s, 5.0)) == 0                  # no whole period: none


def test_steady_and_relative_changes():
    ok = cases.periods_of(np.array([1.0, 1.0005]))
    far = cases.periods_of(np.array([1.0, 1.1]))
    nan = cases.periods_of(np.array([np.nan, np.nan]))
    assert steady({"a": ok, "psi": nan}, 1e-3) == (True, pytest.approx(0.0005 / 1.0005))
    assert not steady({"a": ok, "b": far}, 1e-3)[0]
    assert steady({"a": cases.periods_of(np.array([1.0]))}, 1e-3) == (False, math.inf)
    assert list(relative_changes([0.0, 0.0, 2.0, 0.0])) == [0.0, 1.0, math.inf]


def test_window_mean_and_spread():
    s = DT * np.arange(int(round(6 / DT)) + 1)
    w = window(s, 2.0 + B * np.sin(2 * np.pi * s), start=1.0)
    assert w["mean"] == pytest.approx(2.0, abs=1e-12)          # whole periods of a sine
    assert w["std"] == pytest.approx(B / math.sqrt(2), rel=1e-4)
    assert (w["min"], w["max"]) == pytest.approx((2 - B, 2 + B), abs=1e-4)
    assert (w["from"], w["to"]) == (1.0, 6.0)
    with pytest.raises(ValueError, match="no rows after it"):
        window(s, s, start=7.0)


@pytest.mark.parametrize("period", [0.37, 1.0, 2.3])
def test_find_period(period):
    """A periodic series with a harmonic, under a slow decay and a drift."""
    s = DT * np.arange(int(round(12 / DT)) + 1)
    y = (1 + 0.02 * s + 0.1 * np.exp(-s / 4) + 0.3 * np.sin(2 * np.pi * s / period)
         + 0.1 * np.cos(4 * np.pi * s / period + 1.0))
    assert find_period(s, y, start=1.0) == pytest.approx(period, rel=3e-3)


def test_find_period_refuses():
    s = DT * np.arange(200)
    with pytest.raises(ValueError, match="constant"):
        find_period(s, np.ones_like(s))
    with pytest.raises(ValueError, match="equally spaced"):
        find_period(s**2, np.sin(s))
    with pytest.raises(ValueError, match="no period found"):
        find_period(s, np.exp(3 * s))
    with pytest.raises(ValueError, match="no period found"):
        find_period(s, np.random.default_rng(0).normal(size=s.size))


def _means(n, tau=TAU):
    return {"eta_r": exact_mean(np.arange(n), tau=tau),
            "omega_0": -0.4 + 0.1 * exact_mean(np.arange(n), tau=tau) / M,
            "psi1_r": np.full(n, np.nan)}                    # a Newtonian column: left out


@pytest.mark.parametrize("tau", [0.05, 0.5, 2.5, 8.0])
def test_plan_finishes_where_the_changes_fall_below_tol(tau):
    """The plan stops at the first decision where the last two means agree to tol, which
    for a geometric decay lies at most one period past the first such period."""
    tol, k_max = 1e-3, 40
    m = _means(60, tau)
    done, k = cases.plan(m, tol, k_max)
    assert done
    d = np.maximum(relative_changes(m["eta_r"]), relative_changes(m["omega_0"]))
    first = 1 + int(np.argmax(d <= tol)) + 1                  # periods run when d <= tol
    if first <= k_max:
        assert d[k - 2] <= tol and first <= k <= first + 1
    else:
        assert k == k_max


@pytest.mark.parametrize("tau", [0.5, 2.5, 8.0])
def test_plan_is_the_same_however_far_the_data_go(tau):
    """What a resumed case relies on: run stretch by stretch, the plan asks for targets
    t1 < t2 < ... < k; cut the data anywhere between them (a stop) and the plan asks for
    the next target of that same sequence, and finishes at the same k."""
    tol, k_max = 1e-3, 40
    full = _means(60, tau)
    targets, have = [], 0
    while True:
        done, k = cases.plan({c: v[:have] for c, v in full.items()}, tol, k_max)
        targets.append(k)
        if done:
            break
        assert k > have
        have = k
    assert len(targets) >= 2 and targets[-1] == targets[-2]  # finished where it last ran to
    for cut in range(0, targets[-1] + 5):
        done, k = cases.plan({c: v[:cut] for c, v in full.items()}, tol, k_max)
        if cut >= targets[-1]:
            assert (done, k) == (True, targets[-1])
        else:
            assert not done and k == min(t for t in targets if t > cut)
    if tau > 1:
        assert len(set(targets)) < targets[-1] - 1              # some stretches were long


# --- the command, on run folders made by hand -----------------------------------------------

def _run_folder(folder, disks=1, period=T, end=12.0, shear="steady"):
    """A run folder with a synthetic time series (the columns a run writes)."""
    folder.mkdir(parents=True, exist_ok=True)
    s = DT * np.arange(int(round(end / DT)) + 1)
    cols = {c: np.zeros_like(s) for c in COLUMNS}
    cols.update(time=s, strain=s, shear_rate=np.ones_like(s),
                eta_r=synthetic(s, period=period), sigma12=synthetic(s, period=period),
                psi1_r=synthetic(s, m=2.0, period=period), N1=synthetic(s, m=2.0, period=period))
    for i in range(disks):
        cols.update({f"x_{i}": 0.5 + 0 * s, f"y_{i}": 0.5 + 0 * s, f"u_{i}": 0 * s,
                     f"v_{i}": 0 * s, f"omega_{i}": -0.45 + 0.01 * np.cos(2 * np.pi * s)})
    with open(folder / "timeseries.csv", "w") as f:
        f.write(",".join(cols) + "\n")
        for row in zip(*cols.values()):
            f.write(",".join(f"{v:.17g}" for v in row) + "\n")
    (folder / "parameters.json").write_text(json.dumps({"parameters": {
        "disks": [[0.5, 0.5, 0.2]] * disks, "shear": shear, "L": 1.0, "H": 1.0}}))
    return folder


def test_summary_one_disk(tmp_path):
    folder = _run_folder(tmp_path / "one")
    res = summary(folder, 4.0)
    assert res["period"] == 1.0
    assert set(res["periods"]) == {"eta_r", "psi1_r", "sigma12", "N1", "omega_0"}
    p = res["periods"]["eta_r"]
    assert p["start"] == pytest.approx(np.arange(4, 12))
    assert p["mean"] == pytest.approx(exact_mean(np.arange(4, 12)), abs=2e-6)
    assert res["window"]["eta_r"]["mean"] == pytest.approx(
        np.mean(exact_mean(np.arange(4, 12))), abs=2e-6)
    assert res["change"]["eta_r"] == pytest.approx(
        float(relative_changes(exact_mean(np.arange(10, 12)))[0]), rel=1e-3)


def test_command(tmp_path, capsys):
    one = _run_folder(tmp_path / "one")
    assert main([str(one), "--from-strain", "4"]) == 0
    out = capsys.readouterr().out
    assert "whole periods of strain 1 from strain 4: 8" in out
    assert "relative change of the last two period means" in out
    # six disks: no period of its own; the mean and spread after S, and a period on request
    six = _run_folder(tmp_path / "six", disks=6, period=0.8)
    assert main([str(six), "--from-strain", "4", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["period"] is None and res["periods"] == {}
    assert {f"omega_{i}" for i in range(6)} <= set(res["window"])
    mean = quad(lambda x: synthetic(x, period=0.8), 4, 12)[0] / 8
    var = quad(lambda x: (synthetic(x, period=0.8) - mean) ** 2, 4, 12, limit=200)[0] / 8
    assert res["window"]["eta_r"]["mean"] == pytest.approx(mean, abs=1e-6)
    assert res["window"]["eta_r"]["std"] == pytest.approx(math.sqrt(var), rel=1e-4)
    assert main([str(six), "--from-strain", "4", "--period", "auto", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["period"] == pytest.approx(0.8, rel=3e-3)
    assert main([str(six), "--from-strain", "4", "--period", "0.8", "--columns", "eta_r"]) == 0
    assert "eta_r" in capsys.readouterr().out


def test_defaults_the_file_lacks_are_left_out(tmp_path, capsys):
    """A time series without psi1_r, sigma12 and N1 (a Newtonian record cut by hand): the
    default columns are those it has, with the statistics of the whole file's; named with
    --columns, a missing column is still refused; with none of the defaults, the error says
    to name them."""
    full = _run_folder(tmp_path / "full")
    cut = tmp_path / "cut"
    cut.mkdir()
    (cut / "parameters.json").write_bytes((full / "parameters.json").read_bytes())
    rows = [line.split(",") for line in (full / "timeseries.csv").read_text().splitlines()]
    keep = [k for k, c in enumerate(rows[0]) if c not in ("psi1_r", "sigma12", "N1")]
    (cut / "timeseries.csv").write_text("".join(",".join(r[k] for k in keep) + "\n"
                                                for r in rows))
    a, b = summary(full, 4.0), summary(cut, 4.0)
    assert set(b["window"]) == {"eta_r", "omega_0"}
    assert b["window"]["eta_r"] == a["window"]["eta_r"]
    assert b["periods"]["eta_r"] == a["periods"]["eta_r"]
    assert main([str(cut), "--columns", "psi1_r"]) == 2
    assert "--columns psi1_r: not in" in capsys.readouterr().err
    (cut / "timeseries.csv").write_text("time,strain,shear_rate\n0,0,1\n1,1,1\n")
    assert main([str(cut)]) == 2
    assert "none of the default columns" in capsys.readouterr().err


@pytest.mark.serial
def test_module_runs(tmp_path):
    """``python -m fdsusp.post.average`` as a user types it."""
    one = _run_folder(tmp_path / "one")
    r = subprocess.run([sys.executable, "-m", "fdsusp.post.average", str(one), "--from-strain",
                        "4"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "whole periods of strain 1" in r.stdout


def test_plan_with_tol_zero_runs_to_the_max():
    """tol = 0: never converged before k_max, whatever the data (exactly constant means
    included), in stretches of STRETCH_MAX periods after the first FIRST."""
    k_max = 3 * cases.STRETCH_MAX
    for m in (_means(60), {"eta_r": np.ones(60)}):
        have, targets = 0, []
        while True:
            done, k = cases.plan({c: v[:have] for c, v in m.items()}, 0.0, k_max)
            targets.append(k)
            if done:
                break
            have = k
        assert done and targets[-1] == k_max
        assert targets[:3] == [cases.FIRST, cases.FIRST + cases.STRETCH_MAX,
                               cases.FIRST + 2 * cases.STRETCH_MAX]
