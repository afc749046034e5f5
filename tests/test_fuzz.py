"""Fuzzing the three readers of untrusted text and bytes: nothing but robconf's errors escape.

The log reader (``open_log`` and reading everything in the file), the task-spec loader
(``read_spec``) and the condition evaluator (``parse_condition`` / ``Condition.evaluate``)
get random bytes, random text and random mutations of valid inputs. Any exception other than
a :class:`~robconf.exceptions.RobconfError` (or a crash of the process) is a bug. Example
counts are bounded so the file runs in well under a minute.

``make test`` runs a fixed set of examples (``derandomize``, no example database): the same
inputs on every run and machine, so a pass means the same thing everywhere. ``make fuzz``
(``ROBCONF_FUZZ=explore``) explores: new random examples each run, ten times as many, and
failures kept in ``.hypothesis/`` to replay. An input it finds that hangs or crashes goes to
``tests/data/hostile/`` with a test (as ``hang-mutated.h5`` did).
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml
from conftest import REPO
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robconf.exceptions import RobconfError, SpecError

#: ``make fuzz``: explore new examples instead of the fixed set
EXPLORE = os.environ.get("ROBCONF_FUZZ") == "explore"


def _examples(n: int) -> int:
    return 10 * n if EXPLORE else n


def _database():
    from hypothesis.database import DirectoryBasedExampleDatabase

    return DirectoryBasedExampleDatabase(str(REPO / ".hypothesis" / "fuzz")) if EXPLORE else None


FUZZ = settings(max_examples=_examples(60), deadline=None, suppress_health_check=list(HealthCheck),
                derandomize=not EXPLORE, database=_database())

_TMP = Path(tempfile.mkdtemp(prefix="robconf-fuzz-"))
atexit.register(shutil.rmtree, _TMP, True)


def _valid_log_bytes() -> bytes:
    """A small valid log with a result group and a table, byte-identical on every run.

    Written with h5py directly (no provenance timestamps), so the derandomised mutations
    below hit the same bytes each time and the test is reproducible.
    """
    path = _TMP / "valid.h5"
    if not path.exists():
        import h5py

        rng = np.random.default_rng(0)
        with h5py.File(path, "w", track_order=False) as f:
            f.attrs["robconf_format"] = "robconf-log"
            f.attrs["robconf_format_version"] = 1
            f.create_group("meta").attrs.update({"subject": "S1", "scenario": "test", "notes": "fuzz"})
            robot = f.create_group("streams/robot")
            robot["time"] = np.arange(100) / 250
            robot["time"].attrs["unit"] = "s"
            robot["F_H"] = rng.normal(0, 1, (100, 3))
            robot["F_H"].attrs["unit"] = "N"
            robot.create_dataset("speed", data=np.abs(rng.normal(0.2, 0.05, 100)), chunks=(16,), compression="gzip")
            grip = f.create_group("streams/grip")
            grip["time"] = 0.002 + np.arange(40) / 100
            grip.create_dataset("pressure", data=rng.integers(0, 128, (40, 8, 16)).astype(np.uint8), chunks=(8, 8, 16))
            grip.attrs.update({"cell_max": 127, "wrap_axis": 2, "classes": np.array(["a", "b"], dtype=h5py.string_dtype())})
            conf = f.create_group("confidence")
            conf["time"] = np.arange(5.0)
            conf["C"] = np.linspace(0, 1, 5)
            conf.attrs.update({"robconf_version": "0", "created": "2026-01-01T00:00:00+00:00", "command": "[]",
                               "parameters": "{}", "inputs": "[]"})
            table = f.create_group("reactions")
            table["onset"] = np.arange(3.0)
            table.create_dataset("kind", data=np.array(["unexpected", "unknown", "x"], dtype=object),
                                 dtype=h5py.string_dtype())
            table.attrs["columns"] = np.array(["onset", "kind"], dtype=h5py.string_dtype())
            table.attrs.update({"robconf_version": "0", "created": "2026-01-01T00:00:00+00:00", "command": "[]",
                                "parameters": "{}", "inputs": "[]"})
    return path.read_bytes()


def _read_everything(path: Path) -> None:
    """What the commands do with a log: open, describe, validate, read every signal and group."""
    from robconf.describe import describe_log, validate_log
    from robconf.io import open_log

    with open_log(path) as reader:
        describe_log(reader)
        validate_log(reader)
        for stream in reader.streams:
            reader.stream_attrs(stream)
            for sig in reader.list_signals(stream):
                reader.read_signal(f"{stream}/{sig}")
                for _ in reader.iter_signal(f"{stream}/{sig}", chunk=7):
                    pass
        for path_, kind, _info in reader.walk():
            if kind == "group" and not path_.startswith("/streams"):
                reader.read_group(path_)
        reader.inputs_record()


def _only_robconf_errors(data: bytes, name: str) -> None:
    path = _TMP / name
    path.write_bytes(data)
    try:
        _read_everything(path)
    except RobconfError as exc:
        text = str(exc)
        assert text and "\n" not in text
    finally:
        path.unlink(missing_ok=True)


# --------------------------------------------------------------------------- log reader
def test_log_reader_hanging_input_found_by_fuzzing(monkeypatch):
    """The mutation on which HDF5 loops forever (tests/data/hostile): refused at the read bound."""
    monkeypatch.setenv("ROBCONF_READ_TIMEOUT", "2")
    path = _TMP / "hang.h5"
    path.write_bytes((REPO / "tests" / "data" / "hostile" / "hang-mutated.h5").read_bytes())
    try:
        with pytest.raises(RobconfError, match="did not open within 2 s"):
            _read_everything(path)
    finally:
        path.unlink()


@FUZZ
@given(st.binary(min_size=0, max_size=4096))
def test_log_reader_random_bytes(data):
    _only_robconf_errors(data, "random.h5")


@FUZZ
@given(st.binary(min_size=0, max_size=2048))
def test_log_reader_hdf5_signature_then_random_bytes(data):
    _only_robconf_errors(b"\x89HDF\r\n\x1a\n" + data, "signature.h5")


@st.composite
def _mutations(draw):
    data = bytearray(_valid_log_bytes())
    for _ in range(draw(st.integers(1, 8))):
        kind = draw(st.sampled_from(["flip", "byte", "run", "truncate", "insert", "delete"]))
        pos = draw(st.integers(0, len(data) - 1))
        if kind == "flip":
            data[pos] ^= 1 << draw(st.integers(0, 7))
        elif kind == "byte":
            data[pos] = draw(st.integers(0, 255))
        elif kind == "run":
            n = draw(st.integers(1, 64))
            data[pos:pos + n] = bytes([draw(st.integers(0, 255))]) * len(data[pos:pos + n])
        elif kind == "truncate":
            del data[max(pos, 8):]
        elif kind == "insert":
            data[pos:pos] = draw(st.binary(min_size=1, max_size=16))
        else:
            del data[pos:pos + draw(st.integers(1, 16))]
        if not data:
            break
    return bytes(data)


@settings(FUZZ, max_examples=_examples(150))
@given(_mutations())
def test_log_reader_mutated_valid_log(data):
    _only_robconf_errors(data, "mutated.h5")


@settings(FUZZ, max_examples=_examples(40))
@given(st.integers(0, 1 << 16), st.integers(0, 255))
def test_log_reader_single_byte_anywhere_in_metadata(pos, value):
    # The first few kB hold the superblock and the object headers: damage there is the worst.
    data = bytearray(_valid_log_bytes())
    data[pos % min(len(data), 8192)] = value
    _only_robconf_errors(bytes(data), "metadata.h5")


# --------------------------------------------------------------------------- spec loader
def _bundled_specs() -> list[str]:
    return [p.read_text() for p in sorted((REPO / "configs").glob("*.yaml"))]


def _load(text: str) -> None:
    from robconf.scoring.spec import read_spec

    try:
        read_spec(text + "\n")  # a newline: always text, never a path
    except RobconfError as exc:
        assert str(exc) and "\n" not in str(exc)


@FUZZ
@given(st.text(max_size=400))
def test_spec_loader_random_text(text):
    _load(text)


_YAMLISH = st.text(alphabet=st.sampled_from(list(":-[]{},&*!|>'\"#%@ \n\tabc01.\\?")), max_size=300)


@FUZZ
@given(_YAMLISH)
def test_spec_loader_yaml_punctuation(text):
    _load(text)


_SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20), st.sampled_from(["__import__('os')", "x.__class__", "t_step", "linear", "penalties"]),
)


def _documents():
    keys = st.one_of(st.sampled_from(["task", "t_step", "tau", "observations", "components", "penalties", "rewards",
                                      "signal", "op", "observe", "shape", "zero", "full", "max", "weight", "critical",
                                      "enabled_when", "when", "roles", "confidence"]), st.text(max_size=8))
    return st.recursive(_SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                          st.dictionaries(keys, inner, max_size=5)), max_leaves=30)


@FUZZ
@given(st.dictionaries(st.sampled_from(["task", "t_step", "tau", "observations", "components", "roles"]), _documents(),
                       max_size=6))
def test_spec_loader_random_documents(doc):
    _load(yaml.safe_dump(doc, allow_unicode=True))


@st.composite
def _spec_mutations(draw):
    text = draw(st.sampled_from(_bundled_specs()))
    for _ in range(draw(st.integers(1, 6))):
        pos = draw(st.integers(0, max(len(text) - 1, 0)))
        kind = draw(st.sampled_from(["delete", "insert", "replace", "duplicate-line"]))
        if kind == "delete":
            text = text[:pos] + text[pos + draw(st.integers(1, 20)):]
        elif kind == "insert":
            text = text[:pos] + draw(st.sampled_from(["&a ", "*a", "!!python/object:os.system ", "{", "]", ": ",
                                                        "- ", "\t", "nan", "-.inf", "1e999", "__class__", "'"])) + text[pos:]
        elif kind == "replace":
            text = text[:pos] + draw(st.characters()) + text[pos + 1:]
        else:
            lines = text.splitlines()
            i = pos % max(len(lines), 1)
            text = "\n".join(lines[: i + 1] + lines[i:])
    return text


@settings(FUZZ, max_examples=_examples(120))
@given(_spec_mutations())
def test_spec_loader_mutated_bundled_specs(text):
    _load(text)


@pytest.mark.parametrize("text", [
    "a: &a [x, x]\nb: &b [*a, *a]\nc: &c [*b, *b]\nd: &d [*c, *c]\ne: &e [*d, *d]\nf: &f [*e, *e]\n"
    "g: &g [*f, *f]\nh: &h [*g, *g]\ni: &i [*h, *h]\nj: [*i, *i]\n",
    "x: " + "[" * 5000 + "]" * 5000,
    "x: " + "{a: " * 3000 + "1" + "}" * 3000,
    "!!python/object/apply:os.system ['touch pwned']\n",
    "task: !!python/name:os.system\n",
    "task: x\nt_step: !!binary aGVsbG8=\n",
    "? [a, b]\n: 1\n",
    "task: a\ntask: b\n",
    "\x00\x01\x02",
    "x: '" + "a" * (2 << 20) + "'",
])
def test_spec_loader_hostile_documents(text, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    from robconf.scoring.spec import read_spec

    with pytest.raises(SpecError):
        read_spec(text + "\n")
    assert not (tmp_path / "pwned").exists()


# --------------------------------------------------------------------------- conditions
_COND_ALPHABET = st.sampled_from(list("abxyz_019.()<>=!+-*/%&|~^[]{},'\" \t\n@:;") + [
    " and ", " or ", " not ", "__class__", "__import__", "lambda", "if", "else", "nan", "inf", "1e999",
])


def _parse(text: str):
    from robconf.scoring.conditions import parse_condition

    try:
        return parse_condition(text, "components.c.enabled_when")
    except SpecError as exc:
        assert str(exc) and "\n" not in str(exc)
        return None


@FUZZ
@given(st.text(max_size=200))
def test_condition_random_text(text):
    _parse(text)


@settings(FUZZ, max_examples=_examples(150))
@given(st.lists(_COND_ALPHABET, max_size=40).map("".join))
def test_condition_random_tokens_evaluate_safely(text):
    cond = _parse(text)
    if cond is None:
        return
    rng = np.random.default_rng(len(text))
    env = {name: rng.choice([np.nan, np.inf, -np.inf, 0.0, 1.0, -2.5], 16) for name in cond.names}
    out = cond.evaluate(env, n=16)
    assert out.dtype == bool and out.shape == (16,)


def _expressions():
    leaf = st.one_of(st.sampled_from(["a", "b", "speed", "mu"]), st.floats(-1e6, 1e6).map(lambda v: f"{v:g}"))
    ops = st.sampled_from(["<", "<=", ">", ">=", "==", "!="])
    comp = st.tuples(leaf, ops, leaf).map(" ".join)
    return st.recursive(comp, lambda e: st.one_of(
        st.tuples(e, st.sampled_from(["and", "or"]), e).map(" ".join),
        e.map(lambda x: f"not ({x})"),
        e.map(lambda x: f"({x})"),
    ), max_leaves=12)


@FUZZ
@given(_expressions(), st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=8))
def test_condition_valid_grammar_parses_and_evaluates(text, values):
    from robconf.scoring.conditions import parse_condition

    cond = parse_condition(text)
    env = {name: np.array(values) for name in cond.names}
    out = cond.evaluate(env, n=len(values))
    assert out.dtype == bool and out.shape == (len(values),)


@pytest.mark.parametrize("text", [
    "__import__('os').system('touch pwned')",
    "x.__class__",
    "().__class__.__bases__[0].__subclasses__()",
    "a.__class__.__mro__",
    "open('/etc/passwd')",
    "exec('1')",
    "eval('1')",
    "speed(1)",
    "lambda: 1",
    "a if b else c",
    "[a for a in b]",
    "a[0]",
    "'string' == a",
    "a * 2 > 1",
    "a ** 2 > 1",
    "a @ b",
    "a := 1",
    "a; import os",
    "{a}",
    "(" * 200 + "a" + ")" * 200,
    "not " * 500 + "a",
    "a" + " and a" * 1500,
])
def test_condition_refuses_python(text, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    from robconf.scoring.conditions import parse_condition

    with pytest.raises(SpecError):
        cond = parse_condition(text)
        cond.evaluate({n: np.ones(3) for n in cond.names})
    assert not (tmp_path / "pwned").exists()


# --------------------------------------------------------------------------- import sources
_CSV_CHARS = st.sampled_from(list("0123456789.,;-+eE \t\n\"'#") + ["nan", "inf", "time", "force", "\r\n", "\x00", "é"])


def _import(data: bytes, suffix: str, **options) -> None:
    from robconf.importers import ImportOptions, import_sources

    src = _TMP / f"source{suffix}"
    dest = _TMP / "imported.h5"
    src.write_bytes(data)
    try:
        import_sources([src], dest, ImportOptions(**options))
        from robconf.io import open_log

        with open_log(dest) as r:  # whatever was accepted is a valid log
            assert r.streams
    except RobconfError as exc:
        assert str(exc) and "\n" not in str(exc)
        assert not dest.exists()
    finally:
        src.unlink(missing_ok=True)
        dest.unlink(missing_ok=True)


@FUZZ
@given(st.lists(_CSV_CHARS, max_size=120).map("".join))
def test_csv_import_random_text(text):
    _import(("time,force\n" + text).encode("utf-8"), ".csv")


@FUZZ
@given(st.binary(max_size=600), st.sampled_from([".csv", ".mat"]))
def test_import_random_bytes(data, suffix):
    prefix = b"MATLAB 5.0 MAT-file" if suffix == ".mat" else b""
    _import(prefix + data, suffix)


@FUZZ
@given(st.lists(st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True,
                                                                                   allow_infinity=True)),
                max_size=30))
def test_csv_import_random_numbers(rows):
    _import(("time,force\n" + "".join(f"{t!r},{v!r}\n" for t, v in rows)).encode(), ".csv")


def _valid_mat_bytes() -> bytes:
    path = _TMP / "valid.mat"
    if not path.exists():
        from scipy.io import savemat

        savemat(path, {"t": np.arange(50) / 100, "F": np.arange(150.0).reshape(3, 50),
                       "s": {"x": np.arange(50.0), "name": "run"}})
    return path.read_bytes()


@settings(FUZZ, max_examples=_examples(80))
@given(st.lists(st.tuples(st.integers(0, 1 << 20), st.integers(0, 255)), min_size=1, max_size=6))
def test_mat_import_mutated_valid_file(changes):
    data = bytearray(_valid_mat_bytes())
    for pos, value in changes:
        data[128 + pos % (len(data) - 128)] = value  # past the 128-byte text header
    _import(bytes(data), ".mat", time_column="t")
