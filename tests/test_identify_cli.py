# `dyncal identify` end to end on CSV files, and every bad-input case (exit 2, one line naming the problem).
import csv
import json

import numpy as np
import pytest

from dyncal_gen.cli import main
from dyncal_gen.identify.synthetic import escaping_map, nonlinear_plant, polynomial_system
from dyncal_gen.identify.threads import limit_threads

limit_threads(1)


def write_csv(path, columns: dict):
    names = list(columns)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in zip(*columns.values()):
            w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else v for v in row])
    return str(path)


def plant_csv(path, n, seed, noise=0.0):
    e = nonlinear_plant(n, seed=seed, noise=noise)
    # Column names as some other tool might write them, in a different order, with an extra column.
    return write_csv(path, {"Time [s]": np.arange(n) * 0.1, "Torque (Nm)": e.y, "fuel mass": e.u[:, 0],
                            "n/rpm": e.u[:, 1]})


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("identify")
    return {"train": plant_csv(d / "train.csv", 500, 31, 0.3), "val": plant_csv(d / "val.csv", 300, 32), "dir": d}


ARGS = ["--inputs", "fuel mass,n/rpm", "--output", "Torque (Nm)"]


def test_fit_polynomial_reports_validation_free_run_scores(cli, files, tmp_path):
    out = tmp_path / "m.json"
    png = tmp_path / "fit.png"
    p = cli("identify", "--data", files["train"], "--validate", files["val"], *ARGS, "--model", "polynomial",
            "-o", str(out), "--plot", str(png), "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    for key in ("model", "n_params", "r2", "fit_percent", "rmse", "train_seconds"):
        assert key in r
    assert r["model"] == "polynomial" and 0 < r["n_params"] <= 20 and r["fit_percent"] > 70.0
    assert r["r2"] == pytest.approx(1 - (1 - r["fit_percent"] / 100) ** 2)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    saved = json.loads(out.read_text())
    assert saved["structure"] == "polynomial" and saved["inputs"] == ["fuel mass", "n/rpm"]
    # Same inputs, same bytes.
    out2 = tmp_path / "m2.json"
    cli("identify", "--data", files["train"], "--validate", files["val"], *ARGS, "--model", "polynomial",
        "-o", str(out2), check=True)
    assert out2.read_bytes() == out.read_bytes()
    # A saved model scored again on the validation file gives the same figures.
    e = cli("identify", "--evaluate", str(out), "--data", files["val"], "--json", check=True)
    assert json.loads(e.stdout)["fit_percent"] == pytest.approx(r["fit_percent"], abs=1e-9)


def test_auto_tries_every_structure_and_keeps_the_best(cli, files):
    p = cli("identify", "--data", files["train"], "--split", "0.7", *ARGS, "--model", "auto", "--epochs", "4",
            "--hidden", "4", "--states", "2", "--units", "3", "--json")
    assert p.returncode == 0, p.stderr
    r = json.loads(p.stdout)
    cands = {c["model"]: c["fit_percent"] for c in r["candidates"]}
    assert set(cands) == {"volterra", "polynomial", "narx", "ssnn", "hw"}
    assert r["fit_percent"] == max(cands.values()) and r["model"] == max(cands, key=cands.get)


def test_search_runs_trials(files, capsys):
    rc = main(["identify", "--data", files["train"], "--validate", files["val"], *ARGS, "--model", "narx",
               "--search", "2", "--input-delays", "2", "--output-delays", "2", "--hidden", "3", "--epochs", "3",
               "--seed", "4", "--json"])
    assert rc == 0
    r = json.loads(capsys.readouterr().out)
    assert r["search"]["trials"] == 2 and r["fit_percent"] == max(r["search"]["fits"])


@pytest.fixture
def bad(capsys):
    """Run ``dyncal identify ARGS`` in this process (same entry point as the command); expect exit 2."""
    def run(*args):
        rc = main(["identify", *args])
        err = capsys.readouterr().err
        assert rc == 2, err
        assert "Traceback" not in err and len(err.strip().splitlines()) == 1
        return err
    return run


def test_missing_column_exits_2_in_a_real_process(cli, files):
    p = cli("identify", "--data", files["train"], "--inputs", "fuel mass,boost", "--output", "Torque (Nm)")
    assert p.returncode == 2 and "Traceback" not in p.stderr and len(p.stderr.strip().splitlines()) == 1
    assert "train.csv" in p.stderr and "'boost'" in p.stderr and "column not found" in p.stderr


def test_nan_and_inf_rows(bad, files, tmp_path):
    e = nonlinear_plant(200, seed=1)
    y = e.y.copy()
    y[50] = np.nan
    u = e.u[:, 0].copy()
    u[70] = np.inf
    f = write_csv(tmp_path / "nan.csv", {"u": u, "v": e.u[:, 1], "y": y})
    err = bad("--data", f, "--inputs", "u,v", "--output", "y", "--model", "polynomial")
    assert "nan.csv" in err and "'u'" in err and "not finite" in err and "line 72" in err
    f2 = write_csv(tmp_path / "empty_cell.csv", {"u": e.u[:, 0], "v": e.u[:, 1], "y": list(e.y[:10]) + [""] * 190})
    assert "not finite" in bad("--data", f2, "--inputs", "u,v", "--output", "y", "--model", "polynomial")


def test_constant_signal(bad, tmp_path):
    e = nonlinear_plant(200, seed=2)
    f = write_csv(tmp_path / "const.csv", {"u": e.u[:, 0], "v": np.full(200, 1500.0), "y": e.y})
    err = bad("--data", f, "--inputs", "u,v", "--output", "y", "--model", "polynomial")
    assert "'v'" in err and "constant" in err


def test_too_few_samples_for_the_delays(bad, tmp_path):
    e = nonlinear_plant(60, seed=3)
    f = write_csv(tmp_path / "short.csv", {"u": e.u[:, 0], "v": e.u[:, 1], "y": e.y})
    err = bad("--data", f, "--inputs", "u,v", "--output", "y", "--model", "narx", "--input-delays", "40")
    assert "short.csv" in err and "too few" in err


def test_diverging_training_run(bad, tmp_path):
    e = escaping_map(300, seed=3)
    v = escaping_map(200, seed=4)
    f = write_csv(tmp_path / "chaos.csv", {"u": e.u[:, 0], "y": e.y})
    fv = write_csv(tmp_path / "chaos_val.csv", {"u": v.u[:, 0], "y": v.y})
    err = bad("--data", f, "--validate", fv, "--inputs", "u", "--output", "y", "--model", "polynomial",
               "--input-delays", "1", "--output-delays", "1", "--degree", "2")
    assert "diverged" in err and "chaos.csv" in err


def test_corrupt_and_unknown_model_files(bad, files, tmp_path):
    truncated = tmp_path / "truncated.json"
    truncated.write_text('{"structure": "narx", "format_version": 1, "settings": ')
    assert "not valid JSON" in bad("--evaluate", str(truncated), "--data", files["val"])
    unknown = tmp_path / "unknown.json"
    unknown.write_text(json.dumps({"structure": "kalman", "format_version": 1}))
    err = bad("--evaluate", str(unknown), "--data", files["val"])
    assert "unknown structure 'kalman'" in err
    broken = tmp_path / "broken.json"
    e = polynomial_system(100, seed=1)
    from dyncal_gen.identify import PolynomialNarx
    d = PolynomialNarx().fit(e).to_dict()
    d["params"]["theta"] = d["params"]["theta"][:-1]
    broken.write_text(json.dumps(d))
    assert "corrupt polynomial model" in bad("--evaluate", str(broken), "--data", files["val"],
                                              "--inputs", "fuel mass,n/rpm", "--output", "Torque (Nm)")


def test_option_that_does_not_apply(bad, files):
    err = bad("--data", files["train"], *ARGS, "--model", "narx", "--states", "3")
    assert "--states does not apply to --model narx" in err
