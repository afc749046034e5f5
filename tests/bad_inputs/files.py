"""The files of the hostile-input corpus: broken and hostile logs, specs, models and import sources.

Nothing binary is kept in git: :func:`write_corpus` builds every file of :data:`FILES` into a
folder (``tests/test_bad_inputs.py`` uses a temporary one). The cases that feed them to the
commands are in ``tests/bad_inputs/cases/``, one module per command.
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = ["FILES", "write_corpus"]

FILES: dict[str, Callable[[Path], None]] = {}


def _file(name: str):
    def deco(fn):
        FILES[name] = fn
        return fn

    return deco


def _h5(path: Path, build, *, robconf: bool = True, **kwargs) -> None:
    import h5py

    with h5py.File(path, "w", **kwargs) as f:
        if robconf:
            f.attrs["robconf_format"] = "robconf-log"
            f.attrs["robconf_format_version"] = 1
        build(f)


def _robot_stream(f, n: int = 500, rate: float = 250.0):
    """A small valid robot stream with F_H (T,3) and speed (T,)."""
    g = f.require_group("streams/robot")
    g["time"] = np.arange(n) / rate
    g["time"].attrs["unit"] = "s"
    rng = np.random.default_rng(0)
    g["F_H"] = rng.normal(0, 1, (n, 3))
    g["F_H"].attrs["unit"] = "N"
    g["speed"] = np.abs(rng.normal(0.2, 0.05, n))
    return g


def _grip_stream(f, n: int = 200, rate: float = 100.0):
    g = f.require_group("streams/grip")
    g["time"] = 0.002 + np.arange(n) / rate
    rng = np.random.default_rng(1)
    g["pressure"] = rng.integers(0, 128, (n, 8, 16)).astype(np.uint8)
    g.attrs["cell_max"] = 127
    g.attrs["wrap_axis"] = 2
    return g


def _good_log(f):
    f.create_group("meta").attrs.update({"subject": "S1", "scenario": "test"})
    _robot_stream(f)
    _grip_stream(f)


@_file("good.h5")
def _(p):
    _h5(p, _good_log)


def _good_bytes(folder: Path) -> bytes:
    path = folder / "good.h5"
    if not path.exists():
        FILES["good.h5"](path)
    return path.read_bytes()


@_file("text.h5")
def _(p):
    p.write_text("time,F_H\n0.0,1.0\n0.1,2.0\n")


@_file("empty.h5")
def _(p):
    p.write_bytes(b"")


@_file("random.h5")
def _(p):
    p.write_bytes(np.random.default_rng(7).integers(0, 256, 65536, dtype=np.uint8).tobytes())


@_file("magic-then-garbage.h5")
def _(p):
    # The 8-byte HDF5 signature followed by garbage: h5py.is_hdf5 may say yes.
    p.write_bytes(b"\x89HDF\r\n\x1a\n" + np.random.default_rng(8).integers(0, 256, 4096, dtype=np.uint8).tobytes())


@_file("pickle.h5")
def _(p):
    # A pickle that would run a shell command if anything unpickled it.
    p.write_bytes(b"\x80\x04\x95\x1d\x00\x00\x00\x00\x00\x00\x00\x8c\x02os\x8c\x06system\x93\x8c\x05touch\x85R.")


def _truncated(name: str, cut: Callable[[int], int]):
    @_file(name)
    def _(p):
        data = _good_bytes(p.parent)
        p.write_bytes(data[: cut(len(data))])


_truncated("trunc-4.h5", lambda n: 4)
_truncated("trunc-100.h5", lambda n: 100)
_truncated("trunc-2k.h5", lambda n: 2048)
_truncated("trunc-half.h5", lambda n: n // 2)
_truncated("trunc-last-byte.h5", lambda n: n - 1)


@_file("flipped-bytes.h5")
def _(p):
    # The valid log with its object headers overwritten (bytes 96 to 2048: the root group).
    data = bytearray(_good_bytes(p.parent))
    data[96:2048] = b"\xff" * (2048 - 96)
    p.write_bytes(bytes(data))


@_file("hdf5-crash.h5")
def _(p):
    # One byte of the valid log's metadata changed: found by fuzzing, it makes HDF5 2.0 segfault
    # while reading an attribute. Other HDF5 builds may report it as corrupt instead.
    data = bytearray(_good_bytes(p.parent))
    data[6193] = 228
    p.write_bytes(bytes(data))


@_file("foreign.h5")
def _(p):
    _h5(p, lambda f: f.create_dataset("data", data=np.arange(10.0)), robconf=False)


@_file("matlab73.h5")
def _(p):
    # A MATLAB v7.3 file is HDF5 with a 512-byte user block and variables at the root.
    import h5py

    with h5py.File(p, "w", userblock_size=512) as f:
        f["t"] = np.arange(10.0)[None, :]
        f["F"] = np.zeros((3, 10))
    with open(p, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 .")


@_file("version-2.h5")
def _(p):
    def build(f):
        f.attrs["robconf_format_version"] = 2
        _robot_stream(f)

    _h5(p, build)


@_file("version-string.h5")
def _(p):
    def build(f):
        f.attrs["robconf_format_version"] = "1; import os"
        _robot_stream(f)

    _h5(p, build)


@_file("no-streams.h5")
def _(p):
    _h5(p, lambda f: f.create_group("meta"))


@_file("streams-dataset.h5")
def _(p):
    _h5(p, lambda f: f.create_dataset("streams", data=np.zeros(3)))


@_file("streams-empty.h5")
def _(p):
    _h5(p, lambda f: f.create_group("streams"))


@_file("stream-is-dataset.h5")
def _(p):
    _h5(p, lambda f: f.create_dataset("streams/robot", data=np.zeros(3)))


@_file("stream-no-time.h5")
def _(p):
    _h5(p, lambda f: f.create_dataset("streams/robot/F_H", data=np.zeros((3, 3))))


def _robot_with(name: str, **datasets):
    """A log whose robot stream has its datasets replaced by ``datasets`` (callables of f)."""

    @_file(name)
    def _(p):
        def build(f):
            g = _robot_stream(f)
            for key, make in datasets.items():
                if key in g:
                    del g[key]
                make(g, key)

        _h5(p, build)


def _data(value, **kw):
    return lambda g, key: g.create_dataset(key, data=value, **kw)


def _strings(values):
    import h5py

    return lambda g, key: g.create_dataset(key, data=np.array(values, dtype=object), dtype=h5py.string_dtype())


def _time(values):
    """A time dataset plus signals resized to its length."""

    def make(g, key):
        values_ = np.asarray(values)
        g.create_dataset(key, data=values_)
        n = len(values_) if values_.ndim else 0
        for sig in ("F_H", "speed"):
            shape = (n, 3) if sig == "F_H" else (n,)
            del g[sig]
            g.create_dataset(sig, data=np.zeros(shape))

    return make


_robot_with("time-2d.h5", time=_data(np.zeros((500, 2))))
_robot_with("time-scalar.h5", time=_data(np.float64(0.0)))
_robot_with("time-strings.h5", time=_strings([str(i / 250) for i in range(500)]))
_robot_with("time-bool.h5", time=_data(np.ones(500, dtype=bool)))
_robot_with("time-compound.h5", time=_data(np.zeros(500, dtype=[("sec", "i8"), ("nsec", "i8")])))
_robot_with("time-backwards.h5", time=_time(np.r_[np.arange(250) / 250, np.arange(250) / 250]))
_robot_with("time-duplicate.h5", time=_time(np.r_[0.0, 0.004, 0.004, np.arange(3, 500) / 250]))
_robot_with("time-nan.h5", time=_time(np.r_[np.arange(100) / 250, np.nan, np.arange(101, 500) / 250]))
_robot_with("time-inf.h5", time=_time(np.r_[np.arange(499) / 250, np.inf]))
_robot_with("time-zero-length.h5", time=_time(np.zeros(0)))
_robot_with("signal-strings.h5", speed=_strings(["fast"] * 500))
_robot_with("signal-object-bytes.h5", speed=lambda g, key: g.create_dataset(
    key, data=np.array([np.frombuffer(b"\x80\x04K\x01.", np.uint8)] * 500 + [np.zeros(0, np.uint8)],
                       dtype=object)[:500],
    dtype=__import__("h5py").vlen_dtype(np.uint8)))
_robot_with("signal-complex.h5", speed=_data(np.zeros(500, dtype=np.complex128)))
_robot_with("signal-opaque.h5", speed=_data(np.zeros(500, dtype="V8")))
_robot_with("signal-short.h5", speed=_data(np.zeros(499)))
_robot_with("signal-scalar.h5", speed=_data(np.float64(1.0)))
_robot_with("signal-group.h5", speed=lambda g, key: g.create_group(key))


@_file("soft-link-loop.h5")
def _(p):
    import h5py

    def build(f):
        f["streams"] = h5py.SoftLink("/streams")

    _h5(p, build)


@_file("external-link.h5")
def _(p):
    import h5py

    def build(f):
        g = _robot_stream(f)
        del g["speed"]
        g["speed"] = h5py.ExternalLink(str(p.parent / "good.h5"), "/streams/robot/speed")

    _h5(p, build)


@_file("external-storage.h5")
def _(p):
    # A signal whose bytes are stored outside the file, in /etc/passwd (read as numbers).
    def build(f):
        g = _robot_stream(f)
        del g["speed"]
        g.create_dataset("speed", shape=(500,), dtype="u1", external=[("/etc/passwd", 0, 500)])

    _h5(p, build)


def _zlib_zeros(nbytes: int) -> bytes:
    """A zlib stream of ``nbytes`` zero bytes, built without compressing them all.

    Full flushes make every block independent of the ones before, so one compressed block
    of zeros can be repeated; the Adler-32 of n zeros is (n mod 65521) << 16 | 1.
    """
    block = 1 << 24
    comp = zlib.compressobj(9, zlib.DEFLATED, -15)
    one = comp.compress(b"\0" * block) + comp.flush(zlib.Z_FULL_FLUSH)
    full, rest = divmod(nbytes, block)
    comp = zlib.compressobj(9, zlib.DEFLATED, -15)
    tail = comp.compress(b"\0" * rest) + comp.flush(zlib.Z_FINISH)
    adler = ((nbytes % 65521) << 16) | 1
    return b"\x78\xda" + one * full + tail + struct.pack(">I", adler)


@_file("gzip-bomb-time.h5")
def _(p):
    # time: one gzip chunk of ~4 GB of zeros in a ~4 MB file.
    n = (1 << 29) - 1

    def build(f):
        g = f.create_group("streams/robot")
        ds = g.create_dataset("time", shape=(n,), dtype="f8", chunks=(n,), compression="gzip")
        ds.id.write_direct_chunk((0,), _zlib_zeros(n * 8), 0)

    _h5(p, build)


@_file("gzip-bomb-signal.h5")
def _(p):
    # A valid short stream whose signal is one gzip chunk inflating to ~3 GB.
    n, width = 100, 1 << 22

    def build(f):
        g = _robot_stream(f, n=n)
        del g["speed"]
        ds = g.create_dataset("speed", shape=(n, width), dtype="f8", chunks=(n, width), compression="gzip")
        ds.id.write_direct_chunk((0, 0), _zlib_zeros(n * width * 8), 0)

    _h5(p, build)


@_file("huge-shape-time.h5")
def _(p):
    # A time vector declaring 2**40 samples (8 TB) in a few kB: nothing is stored.
    def build(f):
        g = f.create_group("streams/robot")
        g.create_dataset("time", shape=(1 << 40,), dtype="f8", chunks=(1 << 16,))

    _h5(p, build)


@_file("huge-shape-signal.h5")
def _(p):
    # A valid stream whose signal declares 500 x 2**20 x 2**20 bytes (5e14) in a few kB.
    def build(f):
        g = _robot_stream(f)
        g.create_dataset("F_R", shape=(500, 1 << 20, 1 << 20), dtype="u1", chunks=(1, 1 << 10, 1 << 10))

    _h5(p, build)


@_file("hostile-names.h5")
def _(p):
    # Valid, but meta and names full of markup and terminal escapes: displayed, never interpreted.
    def build(f):
        meta = f.create_group("meta")
        meta.attrs["subject"] = "[/bold] [link=file:///etc/passwd]x[/link] \x1b]0;pwned\x07 \x1b[2J"
        meta.attrs["notes"] = "{__import__('os').system('touch pwned')}"
        g = _robot_stream(f)
        g.attrs["classes"] = np.array(["[red]", "[/]"], dtype=object)

    _h5(p, build)


@_file("link-to-good.h5")
def _(p):
    os.symlink("good.h5", p)


@_file("hardlink-to-good.h5")
def _(p):
    _good_bytes(p.parent)
    os.link(p.parent / "good.h5", p)


@_file("link-to-fifo.h5")
def _(p):
    if not (p.parent / "fifo").exists():
        os.mkfifo(p.parent / "fifo")
    os.symlink("fifo", p)


@_file("weird-attrs.h5")
def _(p):
    # Valid, with attributes of every awkward HDF5 type: they are reported, not fatal.
    import h5py

    def build(f):
        _good_log(f)
        m = f["meta"]
        m.attrs["compound"] = np.array((1, 2.5), dtype=[("a", "i4"), ("b", "f8")])
        m.attrs["reference"] = f["streams"].ref
        m.attrs["nan"] = np.nan
        m.attrs["huge"] = np.uint64(2**64 - 1)
        m.attrs["not_utf8"] = np.bytes_(b"\xff\xfe")
        m.attrs["matrix"] = np.zeros((2, 3))
        m.attrs["empty"] = h5py.Empty("f8")
        f["streams/robot"].attrs["classes"] = np.array((1, 2), dtype=[("a", "i4"), ("b", "i4")])

    _h5(p, build)


@_file("not-a-dir")
def _(p):
    p.write_text("a plain file where a folder is expected\n")


@_file("a-folder")
def _(p):
    p.mkdir()


@_file("fifo")
def _(p):
    os.mkfifo(p)


# --------------------------------------------------------------------------- task specs
GOOD_SPEC = """task: corpus
t_step: 0.1
tau: 0.02
observations:
  speed: {signal: robot/speed}
  force: {signal: robot/F_H, op: norm}
components:
  motion:
    weight: 1.0
    enabled_when: "force > 0.1"
    penalties:
      - {observe: speed, shape: linear, zero: 0.3, full: 0.5}
"""


def _text(name: str, text: str | bytes):
    @_file(name)
    def _(p):
        p.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))


_text("good.yaml", GOOD_SPEC)
_text("spec-billion-laughs.yaml", "a: &a [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"{c}: &{c} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n" for p, c in zip("abcdefgh", "bcdefghi")))
_text("spec-deep.yaml", "task: " + "[" * 10000 + "]" * 10000 + "\n")
_text("spec-deep-mappings.yaml", "task: x\nobservations: " + "{a: " * 2000 + "1" + "}" * 2000 + "\n")
_text("spec-python-tag.yaml", "task: !!python/object/apply:os.system ['touch pwned']\n" + GOOD_SPEC.split("\n", 1)[1])
_text("spec-python-name.yaml", GOOD_SPEC.replace("weight: 1.0", "weight: !!python/name:os.system"))
_text("spec-import.yaml", GOOD_SPEC.replace('"force > 0.1"', "\"__import__('os').system('touch pwned')\""))
_text("spec-class.yaml", GOOD_SPEC.replace('"force > 0.1"', '"force.__class__.__bases__ > 0"'))
_text("spec-call.yaml", GOOD_SPEC.replace('"force > 0.1"', '"open(force) > 0"'))
_text("spec-dunder-name.yaml", GOOD_SPEC.replace('"force > 0.1"', '"__builtins__ > 0"'))
_text("spec-lambda.yaml", GOOD_SPEC.replace('"force > 0.1"', '"(lambda: force)() > 0"'))
_text("spec-not-utf8.yaml", b"task: \xff\xfe\x00bad\n")
_text("spec-binary.yaml", bytes(range(256)) * 4)
_text("spec-list.yaml", "- task\n- t_step\n")
_text("spec-empty.yaml", "")
_text("spec-huge.yaml", "task: x\nnotes: '" + "a" * (3 << 20) + "'\n")
_text("spec-duplicate-keys.yaml", GOOD_SPEC + "tau: 0.5\n")
_text("spec-nan.yaml", GOOD_SPEC.replace("tau: 0.02", "tau: .nan"))
# sensor health (issue 16): the age op and the health section
_SPEED = "{signal: robot/speed}"
_text("spec-age-resample.yaml", GOOD_SPEC.replace(_SPEED, "{signal: robot/speed, op: age, resample: mean}"))
_text("spec-age-tol-nan.yaml", GOOD_SPEC.replace(_SPEED, "{signal: robot/speed, op: age, tol: .nan}"))
_text("spec-health-stale-inf.yaml", GOOD_SPEC + "health: {stale_after: .inf}\n")
_text("spec-health-ignore-unread.yaml", GOOD_SPEC + "health: {ignore: [robot/__import__]}\n")
_text("spec-unknown-signal.yaml", GOOD_SPEC.replace("robot/speed", "robot/nope"))


# --------------------------------------------------------------------------- model / calibration files
@_file("model-pickle.h5")
def _(p):
    # A model file of the right layout whose pipeline is a pickle that would run a command.
    import pickle

    class _Evil:
        def __reduce__(self):
            return (os.system, ("touch pwned",))

    blob = pickle.dumps(_Evil())

    def build(f):
        g = f.create_group("orientation_model")
        g.attrs.update({"format": "robconf-orientation-model", "format_version": 1, "serialisation": "skops"})
        g["pipeline"] = np.frombuffer(blob, dtype=np.uint8)

    _h5(p, build, robconf=False)


@_file("model-untrusted.h5")
def _(p):
    # A skops archive naming os.system: skops would call it if it were trusted.
    import skops.io as sio
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import FunctionTransformer

    blob = sio.dumps(Pipeline([("f", FunctionTransformer(os.system))]))

    def build(f):
        g = f.create_group("orientation_model")
        g.attrs.update({"format": "robconf-orientation-model", "format_version": 1, "serialisation": "skops"})
        g["pipeline"] = np.frombuffer(blob, dtype=np.uint8)

    _h5(p, build, robconf=False)


@_file("model-deep.h5")
def _(p):
    def build(f):
        g = f.create_group("orientation_model")
        for _ in range(200):
            g = g.create_group("x")

    _h5(p, build, robconf=False)


def _pitch_log(name: str, pitch):
    """A good log whose grip stream has a bad ``cell_pitch_m``."""
    def build(f):
        _good_log(f)
        f["streams/grip"].attrs["cell_pitch_m"] = pitch

    FILES[name] = lambda p: _h5(p, build)


for _name, _pitch in (("zero", 0.0), ("negative", -0.004), ("three", np.array([0.004, 0.004, 0.004])),
                      ("text", "4mm")):
    _pitch_log(f"pitch-{_name}.h5", _pitch)


def _grasp_log(p, relabel: Callable[[np.ndarray], np.ndarray]) -> None:
    """A short simulated grasp recording of subject 1 whose labels ``relabel`` rewrites."""
    from robconf.io import write_log
    from robconf.simulation import simulate

    log = simulate("grasp-orientation", seed=3, subject=1, recording="LF", duration=8.0, hold=1.0)
    g = log.streams["grip"]
    g.signals["orientation"] = relabel(g.signals["orientation"]).astype(np.int16)
    write_log(p, log)


@_file("grasp-one-subject.h5")
def _(p):
    _grasp_log(p, lambda lab: lab)


@_file("grasp-unlabelled.h5")
def _(p):
    _grasp_log(p, lambda lab: np.full_like(lab, -1))


@_file("grasp-one-class.h5")
def _(p):
    _grasp_log(p, lambda lab: np.where(lab >= 0, 2, -1))


@_file("calibration-strings.h5")
def _(p):
    import h5py

    def build(f):
        f.attrs["robconf_file"] = "sensor_calibration"
        g = f.create_group("sensor_calibration")
        for key in ("offset", "noise", "gain", "dead", "hot"):
            g.create_dataset(key, data=np.array([["x"] * 16] * 8, dtype=object), dtype=h5py.string_dtype())

    _h5(p, build, robconf=False)


@_file("calibration-nan.h5")
def _(p):
    def build(f):
        f.attrs["robconf_file"] = "sensor_calibration"
        g = f.create_group("sensor_calibration")
        for key in ("offset", "noise", "gain"):
            g[key] = np.full((8, 16), np.nan)
        for key in ("dead", "hot"):
            g[key] = np.zeros((8, 16), dtype=np.uint8)

    _h5(p, build, robconf=False)


# --------------------------------------------------------------------------- logs with bad values
@_file("values-inf.h5")
def _(p):
    def build(f):
        g = _robot_stream(f)
        speed = g["speed"][...]
        speed[100:200] = np.inf
        del g["speed"]
        g["speed"] = speed
        fh = g["F_H"][...]
        fh[50] = -np.inf
        del g["F_H"]
        g["F_H"] = fh
        _grip_stream(f)

    _h5(p, build)


@_file("values-all-nan.h5")
def _(p):
    def build(f):
        g = _robot_stream(f)
        del g["speed"]
        g["speed"] = np.full(500, np.nan)
        del g["F_H"]
        g["F_H"] = np.full((500, 3), np.nan)

    _h5(p, build)


@_file("huge-shape-speed.h5")
def _(p):
    # The spec's speed signal declares 500 x 2**34 float64 (6.9e13 bytes) in a few kB.
    def build(f):
        g = _robot_stream(f)
        del g["speed"]
        g.create_dataset("speed", shape=(500, 1 << 34), dtype="f8", chunks=(1, 1 << 16))

    _h5(p, build)


# --------------------------------------------------------------------------- damaged result groups
def _confidence_log(name: str, **override):
    """A log with a /confidence group (as robconf score writes it) with datasets replaced."""

    @_file(name)
    def _(p):
        import h5py

        def build(f):
            _good_log(f)
            g = f.create_group("confidence")
            k = 20
            data = {"time": np.arange(k) * 0.1, "C": np.linspace(1, 0, k), "phi": np.ones((k, 1)),
                    "loss": np.zeros((k, 1)), "critical": np.array([False])}
            data.update(override)
            for key, value in data.items():
                if callable(value):
                    value(g, key)
                else:
                    g[key] = value
            g.attrs.update({"components": np.array(["motion"], dtype=h5py.string_dtype()), "robconf_version": "0",
                            "created": "2026-01-01T00:00:00+00:00", "command": "[]", "parameters": "{}",
                            "inputs": "[]", "task_spec": GOOD_SPEC})

        _h5(p, build)


_confidence_log("confidence-ok.h5")
_confidence_log("confidence-strings.h5", C=np.array([b"high"] * 20))
_confidence_log("confidence-inf.h5", C=np.r_[np.ones(10), np.full(10, np.inf)])
_confidence_log("confidence-out-of-range.h5", C=np.linspace(-3, 7, 20))
_confidence_log("confidence-time-backwards.h5", time=np.r_[np.arange(10), np.arange(10)] * 0.1)
_confidence_log("confidence-short.h5", C=np.ones(5))
_confidence_log("confidence-2d.h5", C=np.ones((20, 3)))
_confidence_log("confidence-huge.h5", C=lambda g, key: g.create_dataset(key, shape=(1 << 40,), dtype="f8",
                                                                        chunks=(1 << 16,)))
_confidence_log("confidence-phi-strings.h5", phi=np.array([[b"x"]] * 20))


# --------------------------------------------------------------------------- import sources
_text("empty.csv", "")
_text("header-only.csv", "time,force\n")
_text("text-values.csv", "time,force\n0,abc\n0.1,def\n")
_text("truth-no-onset.csv", "time,kind\n1.0,unexpected\n")
_text("truth-text-onset.csv", "onset,kind\n1.0,unknown\nlater,unknown\n")
_text("truth-bad-kind.csv", "onset,kind\n1.0,surprised\n")
_text("truth-binary.csv", b"\xff\xfe\x00onset\x00\x80\x81")
_text("time-backwards.csv", "time,force\n0.0,1\n0.2,2\n0.1,3\n")
_text("time-duplicate.csv", "time,force\n0.0,1\n0.1,2\n0.1,3\n")
_text("time-nan.csv", "time,force\n0.0,1\nnan,2\n0.2,3\n")
_text("values-inf.csv", "time,force\n0.0,1\n0.1,inf\n0.2,-inf\n")
_text("ragged.csv", "time,force\n0.0,1,7\n0.1\n")
_text("binary.csv", bytes(range(256)) * 64)
_text("formula.csv", "time,force\n0,=cmd|' /C calc'!A0\n0.1,@SUM(1+1)\n")
_text("garbage.mat", b"MATLAB 5.0 MAT-file" + bytes(range(256)) * 8)
_text("garbage.bag", b"#ROSBAG V2.0\n" + bytes(range(256)) * 8)
@_file("cycle.mat")
def _(p):
    # MATLAB v7.3 (HDF5): a cell array whose only element refers to the cell itself.
    import h5py

    with h5py.File(p, "w", userblock_size=512) as f:
        f.create_dataset("t", data=np.arange(10.0)[None, :]).attrs["MATLAB_class"] = np.bytes_("double")
        ds = f.create_dataset("c", shape=(1, 1), dtype=h5py.ref_dtype)
        ds.attrs["MATLAB_class"] = np.bytes_("cell")
        ds[0, 0] = ds.ref
    with open(p, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 .")


def _mat73_header(p: Path) -> None:
    with open(p, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 .")


def _cells(*items) -> np.ndarray:
    out = np.empty((1, len(items)), dtype=object)
    for i, item in enumerate(items):
        out[0, i] = item
    return out


def _savemat(name: str, variables: Callable[[], dict]) -> None:
    @_file(name)
    def _(p):
        import scipy.io

        scipy.io.savemat(p, variables())


_savemat("cells-strings.mat", lambda: {"names": _cells("Fx", "Fy", "Fz")})
_savemat("cells-ragged.mat", lambda: {"demos": _cells(np.ones((26, 100)), np.ones((25, 90)))})
_savemat("cells-matrices.mat", lambda: {"demos": _cells(np.ones((6, 100)), np.ones((6, 80)))})
_savemat("record-backwards.mat", lambda: {"rec": _cells(
    {"t": np.arange(5.0), "x": np.arange(5.0)}, {"t": np.arange(5.0), "x": np.arange(5.0)},
    {"t": np.array([0.0, 1.0, 0.5, 2.0, 3.0]), "x": np.arange(5.0)})})
_text("csv-collide.csv", "time,Fx [N],Fx [lbf]\n0,1,2\n1,2,3\n")
_text("csv-time-ms.csv", "time [ms],x\n0,1\n10,2\n")


@_file("mat5-zip-bomb.mat")
def _(p):
    # v5: one compressed variable whose matrix tag declares 2 GB (the zeros are left out: the
    # declared size alone must be refused before anything is inflated).
    body = zlib.compress(struct.pack("<II", 14, 2 << 30) + bytes(4096))
    header = b"MATLAB 5.0 MAT-file, Platform: GLNXA64".ljust(116) + bytes(8) + struct.pack("<H", 0x0100) + b"IM"
    p.write_bytes(header + struct.pack("<II", 15, len(body)) + body)


@_file("mat73-big-chunk.mat")
def _(p):
    import h5py

    with h5py.File(p, "w", userblock_size=512) as f:
        f.create_dataset("x", shape=(1, 1 << 28), dtype="f8", chunks=(1, 1 << 28),
                         compression="gzip").attrs["MATLAB_class"] = np.bytes_("double")
    _mat73_header(p)


@_file("mat73-real-string.mat")
def _(p):
    import h5py

    with h5py.File(p, "w", userblock_size=512) as f:
        dt = np.dtype([("real", "f8"), ("imag", "S4")])
        f.create_dataset("z", data=np.array([(1.0, b"ab"), (2.0, b"cd")], dtype=dt).reshape(1, 2)).attrs[
            "MATLAB_class"] = np.bytes_("double")
    _mat73_header(p)


@_file("mat73-100k-cells.mat")
def _(p):
    import h5py

    with h5py.File(p, "w", userblock_size=512) as f:
        target = f.create_group("#refs#").create_dataset("a", data=np.zeros((1, 1)))
        target.attrs["MATLAB_class"] = np.bytes_("double")
        ds = f.create_dataset("c", data=np.full((1, 100_000), target.ref, dtype=h5py.ref_dtype))
        ds.attrs["MATLAB_class"] = np.bytes_("cell")
    _mat73_header(p)


@_file("cut.xdf")
def _(p):
    data = (Path(__file__).parents[1] / "data" / "xdf" / "minimal.xdf").read_bytes()
    p.write_bytes(data[: len(data) // 2])


@_file("bag-text")
def _(p):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    msg = store.types["std_msgs/msg/String"]
    with Writer(p, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=store)
        for k in range(5):
            writer.write(conn, 10**9 + k, store.serialize_cdr(msg(data=f"hello {k}"), "std_msgs/msg/String"))


_text("pipeline-bomb.yaml", "steps: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"s{i}: &s{i} [*{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}, *{p}]\n"
    for i, p in enumerate(["a"] + [f"s{j}" for j in range(7)])))
_text("pipeline-python.yaml", "steps:\n  - !!python/object/apply:os.system ['touch pwned']\n")
_text("pipeline-shell.yaml", "steps:\n  - score; touch pwned\n  - \"$(touch pwned)\"\n")


def write_corpus(folder: str | os.PathLike) -> Path:
    """Write every corpus file into ``folder`` (created if needed) and return it."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    for name, build in FILES.items():
        path = folder / name
        if not path.exists():
            build(path)
    return folder


# --------------------------------------------------------------------------- cases

def _two_samples(times):
    def build(f):
        f.create_group("meta")
        g = f.require_group("streams/robot")
        g["time"] = np.asarray(times, dtype=np.float64)
        g["speed"] = np.full(len(times), 0.2)
        g["F_H"] = np.ones((len(times), 3))

    return build


for _name, _times in (("time-jump-1e7.h5", [0.0, 1e7]), ("time-1e300.h5", [1e300, 1.0000001e300]),
                      ("time-full-range.h5", [-1.7e308, 1.7e308])):
    FILES[_name] = (lambda times: lambda p: _h5(p, _two_samples(times)))(_times)


def _mat73(p, build):
    import h5py

    with h5py.File(p, "w", userblock_size=512) as f:
        f.create_dataset("t", data=np.arange(10.0)[None, :]).attrs["MATLAB_class"] = np.bytes_("double")
        build(f)
    with open(p, "r+b") as fh:
        fh.write(b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 .")


@_file("external-storage.mat")
def _(p):
    # A v7.3 file whose variable's bytes live in /etc/passwd: importing it must not read them.
    def build(f):
        ds = f.create_dataset("leak", shape=(1, 500), dtype="u1", external=[("/etc/passwd", 0, 500)])
        ds.attrs["MATLAB_class"] = np.bytes_("uint8")

    _mat73(p, build)


@_file("external-link.mat")
def _(p):
    import h5py

    _mat73(p, lambda f: f.__setitem__("leak", h5py.ExternalLink("/etc/passwd", "/x")))


def _skops_model(p, members):
    """A model file whose skops archive is ``members`` (name -> bytes), with declared sizes patched."""
    import io
    import struct
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, (data, _) in members.items():
            zf.writestr(name, data)
    blob = bytearray(buf.getvalue())
    for name, (_, declared) in members.items():
        if declared is not None:  # the central directory's uncompressed size of this member
            at = blob.index(b"PK\x01\x02")
            while blob[at + 46:at + 46 + len(name)] != name.encode():
                at = blob.index(b"PK\x01\x02", at + 4)
            struct.pack_into("<I", blob, at + 24, declared)

    def build(f):
        g = f.create_group("orientation_model")
        g.attrs.update({"format": "robconf-orientation-model", "format_version": 1, "serialisation": "skops"})
        g["pipeline"] = np.frombuffer(bytes(blob), dtype=np.uint8)

    _h5(p, build, robconf=False)


@_file("model-schema-bomb.h5")
def _(p):
    # schema.json declared 1.5 GiB (a padded schema would inflate to that)
    _skops_model(p, {"schema.json": (b'{"__class__": "Pipeline"}', 3 << 29)})


@_file("model-npy-bomb.h5")
def _(p):
    # an .npy member whose header declares a 1.6 GB array in a few bytes
    header = np.lib.format.header_data_from_array_1_0(np.zeros(1))
    header["shape"] = (200_000_000,)
    import io

    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(out, header)
    _skops_model(p, {"schema.json": (b"{}", None), "a.npy": (out.getvalue(), None)})


_BIG_INT = "1" * 5001
_text("spec-inf.yaml", GOOD_SPEC.replace("t_step: 0.1", "t_step: .inf"))
_text("spec-weight-inf.yaml", GOOD_SPEC.replace("weight: 1.0", "weight: .inf"))
_OTHER = ("  other:\n    weight: 1.0e+308\n    penalties:\n"
          "      - {observe: speed, shape: linear, zero: 0.3, full: 0.5}\n")
_text("spec-weight-overflow.yaml", GOOD_SPEC.replace("components:\n", "components:\n" + _OTHER).replace(
    "  motion:\n    weight: 1.0", "  motion:\n    weight: 1.0e+308"))
_text("spec-t-horizon-inf.yaml", GOOD_SPEC + "roles:\n  t_horizon: .inf\n")
_text("spec-big-int.yaml", GOOD_SPEC.replace("tau: 0.02", "tau: " + _BIG_INT))
_text("spec-yaml11-float.yaml", GOOD_SPEC.replace("t_step: 0.1", "t_step: 1.0e12"))
_text("spec-tiny-step.yaml", GOOD_SPEC.replace("t_step: 0.1", "t_step: 1.0e-7"))
_text("pipeline-big-int.yaml", "steps:\n  - score\ntimeout: " + _BIG_INT + "\n")


def _grip_attr(key, value):
    def build(f):
        _good_log(f)
        f["streams/grip"].attrs[key] = value

    return build


FILES["grip-wrap-x.h5"] = lambda p: _h5(p, _grip_attr("wrap_axis", "x"))
FILES["grip-cell-max-0.h5"] = lambda p: _h5(p, _grip_attr("cell_max", 0))
FILES["good-copy.png"] = lambda p: _h5(p, _good_log)  # a log with a figure's name


def _quiet_grip(f):
    _robot_stream(f)
    g = _grip_stream(f)
    del g["pressure"]
    g["pressure"] = np.random.default_rng(2).integers(0, 3, (200, 8, 16)).astype(np.uint8)


FILES["grip-zero.h5"] = lambda p: _h5(p, _quiet_grip)


@_file("good-calibration.h5")
def _(p):
    from robconf.calibration.fit import fit_calibration

    zero = p.parent / "grip-zero.h5"
    if not zero.exists():
        FILES["grip-zero.h5"](zero)
    cal, _ = fit_calibration(str(zero))
    cal.save(p)

