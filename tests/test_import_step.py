"""The import in the library: ``robconf.read_file`` (in memory, no file round trip) and the
``Import`` step, which ``robconf batch`` runs like every other step."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io
from test_import_records import cells

import robconf
from robconf.base import STEPS, step_class
from robconf.batch import parse_pipeline, run_batch
from robconf.exceptions import SpecError, UsageError
from robconf.importers import ImportOptions, import_sources
from robconf.importers.errors import OptionError
from robconf.importers.step import Import
from robconf.io import open_log

REPO = Path(__file__).resolve().parents[1]
WIPING = REPO / "tests" / "data" / "realfiles" / "lasa-rim-wiping"


def write_csv(path: Path, n: int = 200, rate: float = 100.0) -> Path:
    t = np.arange(n) / rate
    rows = "".join(f"{ti:.4f},{np.sin(ti):.6f},{np.cos(ti):.6f},{ti:.3f}\n" for ti in t)
    path.write_text("time,F[0],F[1],grip\n" + rows)
    return path


def test_read_file_equals_the_imported_file(tmp_path):
    src = write_csv(tmp_path / "trial.csv")
    log = robconf.read_file(src, streams=["robot"], units={"F": "N"}, meta={"subject": "s04"})
    import_sources([src], tmp_path / "o.h5", ImportOptions(streams=["robot"], units={"F": "N"},
                                                           meta={"subject": "s04"}))
    saved = robconf.read_log(tmp_path / "o.h5")
    assert log.path is None and log.streams == saved.streams == {"robot": ["F", "grip"]}
    for sig in ("robot/F", "robot/grip"):
        np.testing.assert_array_equal(log.signal(sig).values, saved.signal(sig).values)
        np.testing.assert_array_equal(log.signal(sig).time, saved.signal(sig).time)
    assert log.signal("robot/F").unit == "N" and log.meta["subject"] == "s04"
    assert not any(p.name != "trial.csv" and p.name != "o.h5" for p in tmp_path.iterdir())  # no file written
    saved.close()


def test_read_file_gives_one_log_per_record(tmp_path):
    recs = [{"dt": dt, "F": np.ones((3, n))} for n, dt in ((50, 0.01), (80, 0.02))]
    path = tmp_path / "demos.mat"
    scipy.io.savemat(path, {"proc_data": cells(*recs)})
    logs = robconf.read_file(path)
    assert isinstance(logs, list) and [len(lg.signal("demos/F").time) for lg in logs] == [50, 80]
    assert logs[1].signal("demos/F").time[-1] == pytest.approx(79 * 0.02)
    one = robconf.read_file(path, record=1)
    assert isinstance(one, robconf.Log) and one.signal("demos/F").time[-1] == pytest.approx(79 * 0.02)


def test_read_file_scores_and_reports_the_lasa_file(tmp_path):
    log = robconf.read_file(WIPING / "demos_rim_processed_data.mat", record=0, streams=["robot"],
                            rows=["X:pos=0:3,quat=3:7,F=7:10,tau=10:13", "X_dot:vel=0:3,omega=3:6"])
    spec = robconf.read_spec(WIPING / "wiping.yaml")
    conf = robconf.score(log, spec)
    duration = log.signal("robot/F").time[-1]  # 961 samples of 0.00970 s: 9.32 s
    assert conf.summary()["steps"] == int(duration // 0.1) + 1
    assert conf.summary()["min_C"] < 0.6  # record 0 presses above 35 N (README)
    report = robconf.write_report([log.with_results(conf)], tmp_path / "report.html")
    assert report is not None and (tmp_path / "report.html").stat().st_size > 10_000


@pytest.mark.parametrize("options, error", [
    ({"ratee": 100}, UsageError), ({"rate": -1.0}, robconf.ParameterError),
    ({"rows": ["X:a=3:1"]}, robconf.ParameterError), ({"streams": ["a{b"]}, OptionError),
])
def test_read_file_bad_options(tmp_path, options, error):
    src = write_csv(tmp_path / "trial.csv")
    with pytest.raises(error):
        robconf.read_file(src, **options)


def test_import_is_a_registered_step_with_the_import_options_as_parameters():
    import dataclasses

    assert step_class("import") is Import and "import" in STEPS
    assert Import._param_names() == [f.name for f in dataclasses.fields(ImportOptions)]
    step = Import(rate=100.0, streams=["robot"])
    assert step.get_params()["rate"] == 100.0 and repr(step).startswith("Import(")


def test_import_step_compute_and_run(tmp_path):
    src = write_csv(tmp_path / "trial.csv")
    result = Import(streams=["robot"]).compute(src)
    assert result.log.streams == {"robot": ["F", "grip"]}
    summary = Import(streams=["robot"]).run(src, tmp_path / "o.h5").summary()
    assert summary["streams"]["robot"]["samples"] == 200
    with open_log(tmp_path / "o.h5") as log:
        assert log.streams == ["robot"]


def test_batch_runs_the_import_step_then_scores(tmp_path):
    (tmp_path / "in").mkdir()
    srcs = [write_csv(tmp_path / "in" / f"t{i}.csv", n=300 + 100 * i) for i in range(2)]
    spec = tmp_path / "spec.yaml"
    spec.write_text((WIPING / "wiping.yaml").read_text().replace("signal: robot/vel", "signal: robot/Fxy")
                    .replace("signal: robot/F,", "signal: robot/Fxy,"))
    pipe = parse_pipeline({"steps": [{"import": {"streams": ["robot"], "rows": ["F:Fxy=0:2"]}},
                                     {"score": {"task": str(spec)}}]}, where="p.yaml", base=str(tmp_path))
    out = tmp_path / "out"
    out.mkdir()
    assert run_batch(pipe, [str(s) for s in srcs], out).counts == {"ok": 2, "skipped": 0, "failed": 0}
    for i, _src in enumerate(srcs):
        with open_log(out / f"t{i}.h5") as log:
            assert log.has("/confidence") and len(log.stream_time("robot")) == 300 + 100 * i
            assert log.list_signals("robot") == ["Fxy", "grip"]


def test_a_bad_import_option_in_a_pipeline_is_refused_before_any_log(tmp_path):
    with pytest.raises(SpecError, match="rate"):
        parse_pipeline({"steps": [{"import": {"rate": -5}}]}, where="p.yaml", base=str(tmp_path))
    with pytest.raises(SpecError, match="bad stream name"):
        parse_pipeline({"steps": [{"import": {"streams": ["a b"]}}]}, where="p.yaml", base=str(tmp_path))
