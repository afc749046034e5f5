"""Write the corpus of broken and hostile inputs that robconf must refuse cleanly.

Run as a script to write the files into a folder and list the cases::

    python tests/bad_inputs/make_corpus.py /tmp/corpus

The test ``tests/test_bad_inputs.py`` imports :func:`write_corpus` and :data:`CASES`,
generates the files into a temporary folder (nothing binary is kept in git) and runs every
case through the command line in a resource-limited subprocess.

A case names the command line (``{d}`` is the corpus folder), the exit code it must end with
(2 bad usage or spec, 3 bad data), a regular expression the one-line error message must match,
and the paths that must not exist afterwards. Every file of the corpus is checked to be
unchanged after every case.
"""

from __future__ import annotations

import json
import os
import struct
import sys
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Case", "CASES", "FILES", "write_corpus"]


@dataclass(frozen=True)
class Case:
    """One hostile input and what robconf must answer."""

    id: str
    argv: tuple[str, ...]
    code: int
    message: str
    #: paths (``{d}``-relative) that must not exist after the run
    absent: tuple[str, ...] = ()
    #: corpus file fed on stdin (for ``-`` inputs)
    stdin: str | None = None

    @property
    def command(self) -> str:
        """The top-level command the case exercises (for the coverage check)."""
        return self.argv[0]


# --------------------------------------------------------------------------- file builders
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
    key, data=np.array([np.frombuffer(b"\x80\x04K\x01.", np.uint8)] * 500 + [np.zeros(0, np.uint8)], dtype=object)[:500], dtype=__import__("h5py").vlen_dtype(np.uint8)))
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
def _c(id, argv, code, message, absent=(), stdin=None) -> Case:  # noqa: A002 - the case id
    return Case(id, tuple(argv.split()) if isinstance(argv, str) else tuple(argv), code, message, tuple(absent), stdin)


_LOG_ERRORS = {
    "text.h5": "not an HDF5 file",
    "empty.h5": "is empty",
    "random.h5": "not an HDF5 file",
    "magic-then-garbage.h5": "not an HDF5 file|truncated or corrupt",
    "pickle.h5": "not an HDF5 file",
    "trunc-4.h5": "not an HDF5 file|truncated or corrupt",
    "trunc-100.h5": "truncated or corrupt",
    "trunc-2k.h5": "truncated or corrupt",
    "trunc-half.h5": "truncated or corrupt",
    "trunc-last-byte.h5": "truncated or corrupt",
    "flipped-bytes.h5": "truncated or corrupt",
    "hdf5-crash.h5": "crashed in native code|truncated or corrupt",
    "foreign.h5": "not a robconf log",
    "matlab73.h5": "not a robconf log.*robconf import",
    "version-2.h5": "unsupported robconf log format version 2",
    "version-string.h5": "unsupported robconf log format version",
    "no-streams.h5": "missing /streams",
    "streams-dataset.h5": "missing /streams",
    "streams-empty.h5": "holds no stream",
    "stream-is-dataset.h5": "stream is not a group",
    "stream-no-time.h5": "no time dataset",
    "time-2d.h5": "time must be 1-D",
    "time-scalar.h5": "time must be 1-D",
    "time-strings.h5": "time must be numeric",
    "time-bool.h5": "time must be numeric",
    "time-compound.h5": "time must be numeric",
    "time-backwards.h5": r"not strictly increasing.*time\[250\]",
    "time-duplicate.h5": r"not strictly increasing.*time\[2\]",
    "time-nan.h5": r"time is not finite.*time\[100\]",
    "time-inf.h5": r"time is not finite.*time\[499\]",
    "time-zero-length.h5": "no samples",
    "signal-strings.h5": "signal must be numeric.*speed",
    "signal-object-bytes.h5": "signal must be numeric.*speed",
    "signal-complex.h5": "signal must be numeric.*speed",
    "signal-opaque.h5": "signal must be numeric.*speed",
    "signal-short.h5": "499 samples but its stream time has 500",
    "signal-scalar.h5": "0 samples but its stream time has 500|scalar",
    "signal-group.h5": "not a dataset",
    "soft-link-loop.h5": "streams|truncated or corrupt|link",
    "external-link.h5": "outside the file.*speed",
    "external-storage.h5": "outside the file.*speed",
    "gzip-bomb-time.h5": "chunk.*too large",
    "gzip-bomb-signal.h5": "chunk.*too large",
    "huge-shape-time.h5": "not strictly increasing|too large",
}

CASES: list[Case] = []
for _name, _msg in _LOG_ERRORS.items():
    # The file-level checks are shared by every command through open_log; validate runs them all.
    CASES.append(_c(f"validate-{_name}", f"validate {{d}}/{_name}", 3, _msg))
for _name in ("text.h5", "trunc-half.h5", "time-nan.h5", "signal-strings.h5", "gzip-bomb-signal.h5"):
    CASES.append(_c(f"inspect-{_name}", f"inspect --json {{d}}/{_name}", 3, _LOG_ERRORS[_name]))
CASES += [
    _c("inspect-stdin-garbage", "inspect -", 3, r"not an HDF5 file \(<stdin>", stdin="text.h5"),
    _c("inspect-stdin-empty", "inspect -", 3, r"is empty \(<stdin>", stdin="empty.h5"),
    _c("inspect-fifo", "inspect {d}/fifo", 2, "not a regular file"),
    _c("inspect-missing", "inspect {d}/nope.h5", 2, "log does not exist"),
    _c("inspect-directory", "inspect {d}/a-folder", 2, "is a directory"),
    # simulate: output paths
    _c("simulate-out-missing-dir", "simulate anbot-blasting --duration 20 -o {d}/no/such/dir/x.h5", 2,
       "output folder does not exist", absent=["no"]),
    _c("simulate-out-dir", "simulate anbot-blasting --duration 20 -o {d}/a-folder", 2, "output path is a directory"),
    _c("simulate-out-under-file", "simulate anbot-blasting --duration 20 -o {d}/not-a-dir/x.h5", 2,
       "output folder does not exist|not a directory"),
    _c("simulate-out-unwritable", "simulate anbot-blasting --duration 20 -o /proc/robconf-corpus-test.h5", 2,
       "cannot (write|create)|not writable"),
    _c("simulate-out-fifo", "simulate anbot-blasting --duration 20 -o {d}/fifo", 2, "not a regular file"),
    _c("simulate-bad-option", "simulate anbot-blasting --duration -5 -o {d}/sim.h5", 2, "duration", absent=["sim.h5"]),
    _c("simulate-unknown-scenario", "simulate __import__ -o {d}/sim.h5", 2, "unknown scenario", absent=["sim.h5"]),
    # simulate: sensor faults that cannot be applied (issue 16)
    *[_c(f"simulate-fault-{n}", f"simulate teleop --duration 20 --fault {fault} -o {{d}}/sim.h5", 2, m, ["sim.h5"])
      for n, fault, m in [
          ("unknown-kind", "melt=arm/contact_force@1:2", "unknown fault kind 'melt'"),
          ("no-signal", "frozen=arm/__import__@1:2", "stream 'arm' has no signal '__import__'"),
          ("no-stream", "drift=../../etc:0.1", "the log has no stream"),
          ("empty-span", "stuck=arm/contact_force@500:600", "no sample of arm/contact_force in 500-600 s"),
          ("reversed", "frozen=arm/contact_force@5:1", "must be after its start"),
          ("nan-span", "frozen=arm/contact_force@nan:1", "STREAM/SIGNAL@START:END"),
          ("huge-drift", "drift=arm:1e308", "drift rate must be between"),
          ("no-equals", "frozen", "a fault is KIND=")]],
    _c("simulate-fault-dropout-integer", "simulate anbot-blasting --duration 20 --fault dropout=robot/blast_button@1:2 "
       "-o {d}/sim.h5", 2, "a dropout needs a floating-point signal", absent=["sim.h5"]),
    _c("simulate-set-yaml-object", ["simulate", "anbot-blasting", "--set", "duration=!!python/object/apply:os.system [touch {d}/pwned]",
                                     "-o", "{d}/sim.h5"], 2, "python/object|--set", absent=["sim.h5", "pwned"]),
]

CASES += [
    # report: inputs that are not (readable) logs, outputs it cannot write
    *(_c(f"report-{name}", f"report {{d}}/{name} -o {{d}}/r.html", 3, "no input is a readable robconf log", ["r.html"])
      for name in ("text.h5", "trunc-half.h5", "gzip-bomb-signal.h5", "external-link.h5", "time-nan.h5")),
    _c("report-out-missing-dir", "report {d}/good.h5 -o {d}/no/r.html", 2, "output folder does not exist", ["no"]),
    _c("report-out-dir", "report {d}/good.h5 -o {d}/a-folder", 2, "output path is a directory"),
    _c("report-out-stdout", "report {d}/good.h5 -o -", 2, "cannot go to stdout"),
    _c("report-out-is-input", "report {d}/good.h5 -o {d}/good.h5", 2, "output is the input file"),
    _c("report-out-unwritable", "report {d}/good.h5 -o /proc/robconf-corpus-report.html", 2,
       "cannot (write|create)|not writable"),
]

_T = "--task {d}/good.yaml"
CASES += [
    # score: logs, task specs that are bombs or try to reach Python, outputs
    _c("score-not-hdf5", f"score {{d}}/text.h5 {_T} -o {{d}}/o.h5", 3, "not an HDF5 file", ["o.h5"]),
    _c("score-time-nan", f"score {{d}}/time-nan.h5 {_T} -o {{d}}/o.h5", 3, "time is not finite", ["o.h5"]),
    _c("score-truncated", f"score {{d}}/trunc-half.h5 {_T} -o {{d}}/o.h5", 3, "truncated or corrupt", ["o.h5"]),
    _c("score-external-link", f"score {{d}}/external-link.h5 {_T} -o {{d}}/o.h5", 3, "outside the file", ["o.h5"]),
    _c("score-spec-billion-laughs", "score {d}/good.h5 --task {d}/spec-billion-laughs.yaml -o {d}/o.h5", 2,
       "too many YAML aliases", ["o.h5"]),
    _c("score-spec-deep", "score {d}/good.h5 --task {d}/spec-deep.yaml -o {d}/o.h5", 2, "nested more than", ["o.h5"]),
    _c("score-spec-python-tag", "score {d}/good.h5 --task {d}/spec-python-tag.yaml -o {d}/o.h5", 2,
       "python/object/apply", ["o.h5", "pwned"]),
    _c("score-spec-import", "score {d}/good.h5 --task {d}/spec-import.yaml -o {d}/o.h5", 2,
       "function calls are not allowed.*enabled_when", ["o.h5", "pwned"]),
    _c("score-spec-class", "score {d}/good.h5 --task {d}/spec-class.yaml -o {d}/o.h5", 2,
       "attribute access is not allowed", ["o.h5"]),
    _c("score-spec-call", "score {d}/good.h5 --task {d}/spec-call.yaml -o {d}/o.h5", 2, "function calls are not allowed"),
    _c("score-spec-nan", "score {d}/good.h5 --task {d}/spec-nan.yaml -o {d}/o.h5", 2, r"tau"),
    _c("score-spec-unknown-signal", "score {d}/good.h5 --task {d}/spec-unknown-signal.yaml -o {d}/o.h5", 3,
       "missing signal 'robot/nope'"),
    _c("score-spec-missing", "score {d}/good.h5 --task {d}/nope.yaml -o {d}/o.h5", 2, "task spec does not exist"),
    _c("score-all-nan", f"score {{d}}/values-all-nan.h5 {_T} -o {{d}}/o.h5", 3, "NaN at every"),
    _c("score-huge-shape", f"score {{d}}/huge-shape-speed.h5 {_T} -o {{d}}/o.h5", 3, "scalar signal|too large"),
    _c("score-gzip-bomb", f"score {{d}}/gzip-bomb-signal.h5 {_T} -o {{d}}/o.h5", 3, "chunk.*too large"),
    _c("score-out-is-input", f"score {{d}}/good.h5 {_T} -o {{d}}/good.h5", 2, "output is the input file"),
    _c("score-out-symlink-to-input", f"score {{d}}/good.h5 {_T} -o {{d}}/link-to-good.h5", 2, "output is the input"),
    _c("score-out-hardlink-to-input", f"score {{d}}/good.h5 {_T} -o {{d}}/hardlink-to-good.h5", 2,
       "output is the input"),
    _c("score-out-symlink-to-fifo", f"score {{d}}/good.h5 {_T} -o {{d}}/link-to-fifo.h5", 2, "not a regular file"),
    _c("export-out-symlink-to-input", "export {d}/good.h5 -g robot -o {d}/link-to-good.h5", 2, "output is the input"),
    _c("score-out-is-task-spec", f"score {{d}}/good.h5 {_T} -o {{d}}/good.yaml", 2, "input file"),
    _c("roles-out-is-task-spec", "roles {d}/confidence-ok.h5 --task {d}/good.yaml -o {d}/good.yaml", 2, "input file"),
    _c("score-out-dir", f"score {{d}}/good.h5 {_T} -o {{d}}/a-folder", 2, "output path is a directory"),
    _c("score-out-fifo", f"score {{d}}/good.h5 {_T} -o {{d}}/fifo", 2, "not a regular file"),
    _c("score-out-missing-dir", f"score {{d}}/good.h5 {_T} -o {{d}}/no/dir/o.h5", 2, "output folder does not exist"),
    _c("score-out-unwritable", f"score {{d}}/good.h5 {_T} -o /proc/robconf-corpus.h5", 2, "cannot (create|write)"),
    _c("score-plot-missing-dir", f"score {{d}}/good.h5 {_T} -o {{d}}/o.h5 --plot {{d}}/no/dir/p.png", 2,
       "figure folder does not exist", ["o.h5"]),
    _c("roles-plot-unknown-format", "roles {d}/confidence-ok.h5 --task {d}/good.yaml -o {d}/o.h5 --plot {d}/p.gif", 2,
       r"unknown figure format '\.gif' \(figure path .*p\.gif; use a \.png", ["o.h5", "p.gif"]),
    _c("score-stdout-bad-spec", "score {d}/good.h5 --task {d}/spec-import.yaml -o -", 2, "not allowed"),
    _c("score-stdout-stdin-truncated", f"score - {_T} -o -", 3, r"truncated or corrupt", stdin="trunc-half.h5"),
    _c("export-stdout-no-group", "export {d}/good.h5 -g nope -o -", 3, "no group"),
    _c("score-stdin-garbage", f"score - {_T} -o {{d}}/o.h5", 3, r"not an HDF5 file \(<stdin>", ["o.h5"], stdin="random.h5"),
    # roles
    *[_c(f"roles-{n}", f"roles {{d}}/confidence-{n}.h5 -o {{d}}/o.h5", 3, m, ["o.h5"]) for n, m in [
        ("strings", "numeric|C"), ("inf", r"\[0, 1\]|finite"), ("out-of-range", r"\[0, 1\]"),
        ("time-backwards", "strictly increasing"), ("short", "equal length"), ("2d", "1-D"),
        ("huge", "too large to read"), ("phi-strings", "numeric|phi")]],
    _c("export-confidence-huge", "export {d}/confidence-huge.h5 -g confidence -o {d}/o.csv", 3, "too large to read"),
    _c("validate-confidence-short", "validate {d}/confidence-short.h5", 3, "5 rows but the group's time has 20"),
    _c("roles-no-confidence", f"roles {{d}}/good.h5 {_T} -o {{d}}/o.h5", 3, "no /confidence", ["o.h5"]),
    _c("roles-not-hdf5", "roles {d}/pickle.h5 -o {d}/o.h5", 3, "not an HDF5 file", ["o.h5", "pwned"]),
    _c("roles-spec-import", "roles {d}/good.h5 --task {d}/spec-import.yaml -o {d}/o.h5", 2, "not allowed", ["pwned"]),
    _c("roles-bad-threshold", f"roles {{d}}/good.h5 {_T} -o {{d}}/o.h5 --c-thresh 7", 2,
       r"--c-thresh must be a number in \(0, 1\)"),
    _c("roles-sweep-python", f"roles {{d}}/good.h5 {_T} -o {{d}}/o.h5 --sweep __import__=1:2:0", 2,
       r"--sweep must be .*PARAM one of .*got '__import__=1:2:0'"),
    # spec check / fit
    *[_c(f"spec-check-{n}", f"spec check {{d}}/spec-{n}.yaml", 2, m, ["pwned"]) for n, m in [
        ("billion-laughs", "too many YAML aliases"), ("deep", "nested more than"), ("deep-mappings", "nested more than"),
        ("python-tag", "python/object/apply"), ("python-name", "python/name"), ("import", "function calls"),
        ("class", "attribute access"), ("call", "function calls"), ("dunder-name", "unknown observation '__builtins__'"),
        ("lambda", "unexpected character"), ("not-utf8", "not UTF-8"), ("binary", "not UTF-8"),
        ("list", "must be a YAML mapping"), ("empty", "must be a YAML mapping"), ("huge", "larger than"),
        ("duplicate-keys", "duplicate key 'tau'"), ("nan", "tau"),
        ("age-resample", r"does not apply to op age \(observations.speed.resample"),
        ("age-tol-nan", r"observations.speed.tol"), ("health-stale-inf", r"health.stale_after"),
        ("health-ignore-unread", r"not a signal the spec reads \(health.ignore\[0\]")]],
    _c("spec-check-missing", "spec check {d}/nope.yaml", 2, "does not exist"),
    _c("spec-check-bad-log", "spec check {d}/good.yaml --log {d}/trunc-2k.h5", 3, "truncated or corrupt"),
    _c("spec-fit-bad-log", "spec fit {d}/good.yaml {d}/text.h5 -o {d}/o.yaml", 3, "not an HDF5 file", ["o.yaml"]),
    _c("spec-fit-out-is-spec", "spec fit {d}/good.yaml {d}/good.h5 -o {d}/good.yaml", 2, "output is the task spec"),
    _c("spec-fit-out-dir", "spec fit {d}/good.yaml {d}/good.h5 -o {d}/a-folder", 2, "output path is a directory"),
    # calibrate
    _c("calibrate-fit-not-hdf5", "calibrate fit --zero {d}/text.h5 -o {d}/o.h5", 3, "not an HDF5 file", ["o.h5"]),
    _c("calibrate-fit-loaded-zero", "calibrate fit --zero {d}/good.h5 -o {d}/o.h5", 3, "zero recording looks loaded"),
    _c("calibrate-fit-out-is-input", "calibrate fit --zero {d}/good.h5 -o {d}/good.h5", 2, "output is the input"),
    _c("calibrate-apply-pickle", "calibrate apply {d}/good.h5 --calibration {d}/pickle.h5 -o {d}/o.h5", 3,
       "not an HDF5 file", ["o.h5", "pwned"]),
    _c("calibrate-apply-log-as-calibration", "calibrate apply {d}/good.h5 --calibration {d}/good.h5 -o {d}/o.h5", 3,
       "not a robconf calibration file"),
    _c("calibrate-apply-strings", "calibrate apply {d}/good.h5 --calibration {d}/calibration-strings.h5 -o {d}/o.h5",
       3, "calibration offset"),
    _c("calibrate-apply-nan", "calibrate apply {d}/good.h5 --calibration {d}/calibration-nan.h5 -o {d}/o.h5", 3,
       "non-finite"),
    *[_c(f"calibrate-fit-pitch-{n}", f"calibrate fit --zero {{d}}/pitch-{n}.h5 -o {{d}}/o.h5", 3, m, ["o.h5"])
      for n, m in [("zero", "cell_pitch_m must be > 0 m, got 0.0"), ("negative", "cell_pitch_m must be > 0 m"),
                   ("three", "cell_pitch_m has 3 values"), ("text", "cell_pitch_m must be a number or a pair")]],
    _c("calibrate-apply-pressure-int8",
       "calibrate apply {d}/good.h5 --calibration {d}/calibration-nan.h5 -o {d}/o.h5 --pressure int8", 2,
       "--pressure must be one of 'float32', 'float16'", ["o.h5"]),
    _c("calibrate-apply-truncated-calibration",
       "calibrate apply {d}/good.h5 --calibration {d}/trunc-half.h5 -o {d}/o.h5", 3, "truncated or corrupt"),
    # orientation models: pickles and unknown types are never loaded
    _c("predict-raw-pickle", "predict-orientation {d}/good.h5 --model {d}/pickle.h5 -o {d}/o.h5", 3,
       "not an HDF5 file", ["o.h5", "pwned"]),
    _c("predict-model-pickle", "predict-orientation {d}/good.h5 --model {d}/model-pickle.h5 -o {d}/o.h5", 3,
       "holds a pickle", ["o.h5", "pwned"]),
    _c("predict-model-untrusted", "predict-orientation {d}/good.h5 --model {d}/model-untrusted.h5 -o {d}/o.h5", 3,
       "untrusted type 'posix.system'", ["o.h5"]),
    _c("predict-model-deep", "predict-orientation {d}/good.h5 --model {d}/model-deep.h5 -o {d}/o.h5", 3,
       "nested more than"),
    _c("predict-log-as-model", "predict-orientation {d}/good.h5 --model {d}/good.h5 -o {d}/o.h5", 3,
       "not a robconf model file"),
    _c("predict-model-missing", "predict-orientation {d}/good.h5 --model {d}/nope.h5 -o {d}/o.h5", 2,
       "model file does not exist"),
    _c("train-not-hdf5", "train-orientation {d}/text.h5 -o {d}/o.h5", 3, "not an HDF5 file", ["o.h5"]),
    _c("train-unlabelled", "train-orientation {d}/good.h5 -o {d}/o.h5", 3, "recording", ["o.h5"]),
    _c("train-out-dir", "train-orientation {d}/good.h5 -o {d}/a-folder", 2, "output path is a directory"),
    _c("train-evaluate-one-subject", "train-orientation {d}/grasp-one-subject.h5 --evaluate all -o {d}/o.h5", 3,
       "needs two or more subjects", ["o.h5"]),
    _c("train-labels-all-unlabelled", "train-orientation {d}/grasp-unlabelled.h5 -o {d}/o.h5", 3,
       r"every label is -1 \(no frame is labeled\)", ["o.h5"]),
    _c("train-one-class", "train-orientation {d}/grasp-one-class.h5 --evaluate none -o {d}/o.h5", 3,
       r"single class \(P3\)", ["o.h5"]),
    # detect-reactions
    _c("reactions-no-force", "detect-reactions {d}/good.h5 -o {d}/o.h5", 2, "no grasp-force signal", ["o.h5"]),
    _c("reactions-all-nan", "detect-reactions {d}/values-all-nan.h5 --signal robot/speed -o {d}/o.h5", 3,
       "every sample is NaN"),
    _c("reactions-huge-shape", "detect-reactions {d}/huge-shape-speed.h5 --signal robot/speed -o {d}/o.h5", 3,
       "too large to read"),
    _c("reactions-gzip-bomb", "detect-reactions {d}/gzip-bomb-signal.h5 --signal robot/speed -o {d}/o.h5", 3,
       "chunk.*too large"),
    _c("reactions-strings", "detect-reactions {d}/signal-strings.h5 --signal robot/speed -o {d}/o.h5", 3,
       "must be numeric"),
    _c("reactions-attribute-address", "detect-reactions {d}/good.h5 --signal robot/speed.__class__ -o {d}/o.h5", 3,
       "missing signal"),
    _c("reactions-out-is-input", "detect-reactions {d}/good.h5 --signal robot/speed -o {d}/good.h5", 2,
       "output is the input"),
    *[_c(f"reactions-{name}", f"detect-reactions {{d}}/good.h5 --signal robot/speed {flag} {value} -o {{d}}/o.h5",
         2, f"{flag} must be a number > 0", ["o.h5"])
      for name, flag, value in [("noise-zero", "--noise", "0"), ("noise-negative", "--noise", "-0.1"),
                                ("threshold-zero", "--threshold", "0"), ("threshold-negative", "--threshold", "-2"),
                                ("min-snr-zero", "--min-snr", "0")]],
    _c("reactions-min-increase-negative",
       "detect-reactions {d}/good.h5 --signal robot/speed --min-increase -1 -o {d}/o.h5", 2,
       "--min-increase must be a number ≥ 0", ["o.h5"]),
    *[_c(f"reactions-{name}",
         f"detect-reactions {{d}}/good.h5 --signal robot/speed --truth {{d}}/{csv} -o {{d}}/o.h5",
         code, message, ["o.h5"])
      for name, csv, code, message in [
          ("truth-no-onset", "truth-no-onset.csv", 3, "no 'onset' column"),
          ("truth-text", "truth-text-onset.csv", 3, "line 3: onset 'later' is not a number"),
          ("truth-bad-kind", "truth-bad-kind.csv", 3, "unknown kind 'surprised'"),
          ("truth-binary", "truth-binary.csv", 3, "cannot read the truth CSV"),
          ("truth-missing", "nope.csv", 2, "truth CSV does not exist")]],
    # import: broken sources
    *[_c(f"import-{n}", f"import {{d}}/{n} -o {{d}}/o.h5", code, m, ["o.h5"]) for n, code, m in [
        ("empty.csv", 3, "empty"), ("header-only.csv", 3, "no samples"), ("text-values.csv", 3, "non-numeric cell"),
        ("time-backwards.csv", 3, "backwards"), ("time-duplicate.csv", 3, "time repeats"),
        ("time-nan.csv", 3, "not finite"), ("ragged.csv", 3, "row has 3 cells"), ("binary.csv", 3, "binary"),
        ("formula.csv", 3, "non-numeric cell"), ("garbage.mat", 3, "not a readable MATLAB"),
        ("garbage.bag", 3, "not a readable ROS bag"), ("text.h5", 3, "unknown format"),
        ("cycle.mat", 3, "cannot be read|cycle|recursi")]],
    _c("import-out-is-input", "import {d}/values-inf.csv -o {d}/values-inf.csv", 2, "output is the input"),
    # import: what lab pipelines write, gone wrong (issues 15 and 20)
    _c("import-cells-strings", "import {d}/cells-strings.mat --rate 10 -o {d}/o.h5", 3,
       "no numeric variables.*cell array of 3 strings", ["o.h5"]),
    _c("import-cells-ragged", "import {d}/cells-ragged.mat --rate 10 -o {d}/o_{record}.h5", 3,
       "cell array demos is ragged", ["o_0.h5", "o_1.h5"]),
    _c("import-rows-length", "import {d}/cells-matrices.mat --rate 10 --rows x,y,z -o {d}/o_{record}.h5", 2,
       "--rows must be 6 names, one per row of demos", ["o_0.h5", "o_1.h5"]),
    _c("import-record-backwards", "import {d}/record-backwards.mat -o {d}/log_{record}.h5", 3,
       "time is not strictly increasing", ["log_0.h5", "log_1.h5", "log_2.h5"]),
    _c("import-csv-collide", "import {d}/csv-collide.csv -o {d}/o.h5", 3, "both become the signal 'Fx'", ["o.h5"]),
    _c("import-csv-time-unit-twice", "import {d}/csv-time-ms.csv --unit time=s -o {d}/o.h5", 2,
       "the source says time is in ms", ["o.h5"]),
    _c("import-mat5-zip-bomb", "import {d}/mat5-zip-bomb.mat --rate 10 -o {d}/o.h5", 3,
       "compressed variable (inflates to|too large to read)", ["o.h5"]),
    _c("import-mat73-big-chunk", "import {d}/mat73-big-chunk.mat --rate 10 -o {d}/o.h5", 3, "chunk too large",
       ["o.h5"]),
    _c("import-mat73-real-string", "import {d}/mat73-real-string.mat --rate 10 -o {d}/o.h5", 3,
       "no numeric", ["o.h5"]),
    _c("import-mat73-100k-cells", "import {d}/mat73-100k-cells.mat --rate 10 -o {d}/o.h5", 3, "no numeric",
       ["o.h5"]),
    _c("import-xdf-cut", "import {d}/cut.xdf -o {d}/o.h5", 3, "XDF file is truncated", ["o.h5"]),
    _c("import-bag-no-numbers", "import {d}/bag-text -o {d}/o.h5", 3, "no topic of the bag has numeric fields",
       ["o.h5"]),
    _c("import-out-missing-dir", "import {d}/values-inf.csv -o {d}/no/dir/o.h5", 2, "output folder does not exist"),
    # export
    _c("export-not-hdf5", "export {d}/text.h5 -g robot -o {d}/o.csv", 3, "not an HDF5 file", ["o.csv"]),
    _c("export-no-group", "export {d}/good.h5 -g nope -o {d}/o.csv", 3, "no group 'nope'", ["o.csv"]),
    _c("export-path-traversal", "export {d}/good.h5 -g ../../etc -o {d}/o.csv", 3, "no group", ["o.csv"]),
    _c("export-out-is-input", "export {d}/good.h5 -g robot -o {d}/good.h5", 2, "output is the input"),
    _c("export-out-dir", "export {d}/good.h5 -g robot -o {d}/a-folder", 2, "output path is a directory"),
    _c("export-out-unwritable", "export {d}/good.h5 -g robot -o /proc/robconf-corpus.csv", 2, "cannot (access|create|write)"),
    _c("spec-fit-out-unwritable", "spec fit {d}/good.yaml {d}/good.h5 -o /proc/robconf-corpus.yaml", 2,
       "cannot (access|create|write)"),
    _c("score-plot-unwritable", f"score {{d}}/good.h5 {_T} -o {{d}}/o.h5 --plot /proc/robconf-corpus.png", 2,
       "cannot (access|create|write)", ["o.h5"]),
    _c("export-bad-format", "export {d}/good.h5 -g robot --format exe -o {d}/o.csv", 2, "unknown export format"),
    _c("export-huge-shape", "export {d}/huge-shape-signal.h5 -g robot -o {d}/o.csv", 3, "too large to read"),
    # batch: pipeline files
    _c("batch-python-tag", "batch {d}/pipeline-python.yaml {d}/good.h5 -o {d}/a-folder", 2, "python/object", ["pwned"]),
    _c("batch-shell-step", "batch {d}/pipeline-shell.yaml {d}/good.h5 -o {d}/a-folder", 2, "unknown step", ["pwned"]),
    _c("batch-alias-bomb", "batch {d}/pipeline-bomb.yaml {d}/good.h5 -o {d}/a-folder", 2, "unknown step|alias"),
    _c("batch-deep", "batch {d}/spec-deep.yaml {d}/good.h5 -o {d}/a-folder", 2, "nested|deep|steps"),
    _c("batch-missing-pipeline", "batch {d}/nope.yaml {d}/good.h5 -o {d}/a-folder", 2, "does not exist"),
    # live / replay: every case fails before liblsl is loaded (no LSL traffic from this corpus)
    _c("live-spec-deep", "live --task {d}/spec-deep.yaml", 2, "nested more than"),
    _c("live-record-no-folder", "live --task {d}/good.yaml --record {d}/no-such-dir/r.h5", 2,
       "output folder does not exist"),
    _c("live-bad-map", "live --task {d}/good.yaml --map robot-F_H", 2, "is not STREAM/SIGNAL=CHANNEL"),
    _c("live-bad-input", "live --task {d}/good.yaml --in robot", 2, "is not NAME=LSL_STREAM"),
    _c("replay-not-hdf5", "replay {d}/text.h5 --lsl", 3, "not an HDF5 file"),
    _c("replay-no-lsl", "replay {d}/good.h5", 2, "give --lsl"),
    _c("replay-bad-speed", "replay {d}/good.h5 --lsl --speed 0", 2, "speed must be a positive number"),
    _c("replay-no-stream", "replay {d}/good.h5 --lsl --stream nope", 2, "no stream 'nope' in the log"),
    _c("demo-no-samples", "demo --samples {d}/a-folder --out {d}/demo-out", 2, "sample logs|not found|no ",
       ["demo-out"]),
]


# --------------------------------------------------------------------------- issue 20 (reliability round 2)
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
_OTHER = "  other:\n    weight: 1.0e+308\n    penalties:\n      - {observe: speed, shape: linear, zero: 0.3, full: 0.5}\n"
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

CASES += [
    _c("import-mat73-external-storage", "import {d}/external-storage.mat -o {d}/o.h5", 3, "outside the file.*leak",
       ["o.h5"]),
    _c("import-mat73-external-link", "import {d}/external-link.mat -o {d}/o.h5", 3, "outside the file.*leak", ["o.h5"]),
    *[_c(f"score-{n}", f"score {{d}}/{n}.h5 {_T} -o {{d}}/o.h5", 3, m, ["o.h5"]) for n, m in [
        ("time-jump-1e7", r"update grid too large: 1e\+08 steps .*limit 1e\+07"),
        ("time-1e300", "update grid too large"), ("time-full-range", "update grid too large: inf steps")]],
    _c("score-spec-tiny-step", "score {d}/good.h5 --task {d}/spec-tiny-step.yaml -o {d}/o.h5", 3,
       r"update grid too large: 2e\+07 steps of 1e-07 s", ["o.h5"]),
    *[_c(f"spec-check-{n}", f"spec check {{d}}/spec-{n}.yaml", 2, m) for n, m in [
        ("inf", r"must be a finite number \(t_step"), ("weight-inf", r"must be a finite number \(components.motion"),
        ("weight-overflow", "weights of the components sum beyond"),
        ("t-horizon-inf", r"must be a finite number \(roles.t_horizon"),
        ("big-int", "number in the spec is too long"),
        ("yaml11-float", r"must be a number \(t_step; YAML reads 1.0e12 as text; write 1.0e\+12")]],
    _c("batch-pipeline-big-int", "batch {d}/pipeline-big-int.yaml {d}/good.h5 -o {d}/a-folder", 2,
       "pipeline is not valid YAML.*4300 digits"),
    _c("simulate-set-big-int", f"simulate anbot-blasting --set duration={_BIG_INT} -o {{d}}/sim.h5", 2,
       "--set duration: .* is not a plain value", ["sim.h5"]),
    _c("roles-t-horizon-huge", "roles {d}/confidence-ok.h5 --task {d}/good.yaml -o {d}/o.h5 --t-horizon 1e300", 2,
       r"--t-horizon must be .*at most 1e\+07·t_step", ["o.h5"]),
    _c("roles-t-horizon-inf", "roles {d}/confidence-ok.h5 --task {d}/good.yaml -o {d}/o.h5 --t-horizon inf", 2,
       "--t-horizon", ["o.h5"]),
    _c("score-plot-is-input", f"score {{d}}/good-copy.png {_T} -o {{d}}/o.h5 --plot {{d}}/good-copy.png", 2,
       r"figure is the input file \(.*good-copy.png", ["o.h5"]),
    _c("score-plot-is-task-spec", f"score {{d}}/good.h5 {_T} -o {{d}}/o.h5 --plot {{d}}/good.yaml", 2,
       "unknown figure format", ["o.h5"]),
    _c("score-plot-is-output", f"score {{d}}/good.h5 {_T} -o {{d}}/both.png --plot {{d}}/both.png", 2,
       "the figure and the output log are the same file", ["both.png"]),
    _c("calibrate-apply-wrap-axis-x", "calibrate apply {d}/grip-wrap-x.h5 --calibration {d}/good-calibration.h5 "
       "-o {d}/o.h5", 3, r"attr wrap_axis must be 1 .* got 'x'", ["o.h5"]),
    _c("calibrate-fit-cell-max-0", "calibrate fit --zero {d}/grip-cell-max-0.h5 -o {d}/o.h5", 3,
       r"attr cell_max must be an integer ≥ 1 .*got 0", ["o.h5"]),
    _c("predict-model-schema-bomb", "predict-orientation {d}/good.h5 --model {d}/model-schema-bomb.h5 -o {d}/o.h5", 3,
       r"model archive inflates to 1611 MB \(limit 256 MB\)", ["o.h5"]),
    _c("predict-model-npy-bomb", "predict-orientation {d}/good.h5 --model {d}/model-npy-bomb.h5 -o {d}/o.h5", 3,
       r"model array a.npy declares 1.6e\+03 MB", ["o.h5"]),
]


def cases_for(commands: set[str] | None = None) -> list[Case]:
    """The cases, optionally only those of the given top-level commands."""
    return [c for c in CASES if commands is None or c.command in commands]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: make_corpus.py FOLDER", file=sys.stderr)
        return 2
    folder = write_corpus(argv[0])
    listing = [
        {"id": c.id, "argv": [a.replace("{d}", str(folder)) for a in c.argv], "code": c.code, "message": c.message}
        for c in CASES
    ]
    (folder / "cases.json").write_text(json.dumps(listing, indent=1))
    print(f"{len(FILES)} files and {len(CASES)} cases in {folder}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
