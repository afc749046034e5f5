"""The ``robconf`` Typer app: command discovery and the one place errors become exit codes."""

from __future__ import annotations

import errno
import importlib
import logging
import pkgutil
import sys
import traceback

import typer
from typer._coercion import RuntimeParam
from typer.core import TyperGroup

from robconf.exceptions import RobconfError

from . import commands as _commands
from .output import printable as _printable

EPILOG = (
    "Example: robconf simulate anbot-blasting -o run.h5 --seed 1 && "
    "robconf score run.h5 -o scored.h5 && robconf roles scored.h5 -o roles.h5 --plot roles.png"
)


def _fail(message: str, code: int) -> None:
    typer.echo(f"error: {_printable(message)}", err=True)
    raise typer.Exit(code)


_DISK_FULL = {
    errno.ENOSPC: "no space left on the device",
    errno.EFBIG: "file size limit reached",
    errno.EDQUOT: "disk quota exceeded",
}


_ENVIRONMENT = {errno.ENOENT, errno.EACCES, errno.EPERM, errno.EROFS, errno.ENOTDIR, errno.EISDIR, errno.ENAMETOOLONG,
                errno.ELOOP, errno.ETXTBSY, errno.EBUSY}


class _Plain(RuntimeParam):
    """A flag's value (``--help``, ``--debug``, a count ``-vv``): a bool or an int by construction."""

    def _coerce_value(self, value, param, ctx):
        return self.annotation(value)


def _plain_flags(params: list) -> list:
    """Give flags (``--help``, ``--debug``, ``-vv``) a plain coercion instead of typer's pydantic one.

    typer coerces an option's value through a pydantic TypeAdapter built on first use; for a
    group's own flags that imports pydantic (0.15 s of CPU) before any ``robconf CMD --help`` can
    print (docs/method.md §8: start fast). A flag's value is a bool or a count by construction.
    """
    for param in params:
        flag = getattr(param, "is_flag", False) or getattr(param, "count", False)
        annotation = getattr(getattr(param, "type_descriptor", None), "annotation", None)
        if flag and annotation in (bool, int) and getattr(param, "_runtime_param", ()) is None:
            param._runtime_param = _Plain(parameter_info=param.type_descriptor.parameter_info, annotation=annotation)
    return params


class RobconfGroup(TyperGroup):
    """Turns every error raised below the top-level group into docs/method.md §8's one-line form."""

    def get_params(self, ctx: typer.Context) -> list:  # type: ignore[override]
        return _plain_flags(super().get_params(ctx))

    def resolve_command(self, ctx: typer.Context, args: list[str]):  # type: ignore[override]
        name, command, rest = super().resolve_command(ctx, args)
        todo = [command] if command is not None else []
        while todo:  # a command group's own --help is parsed before its command's: plain too
            cmd = todo.pop()
            _plain_flags(cmd.get_params(ctx))
            todo.extend(getattr(cmd, "commands", {}).values())
        return name, command, rest

    def invoke(self, ctx: typer.Context):  # type: ignore[override]
        from robconf import _inputs

        _inputs.start()  # outputs must not replace files this command reads
        try:
            return self._invoke(ctx)
        finally:
            _inputs.stop()

    def _invoke(self, ctx: typer.Context):
        debug = bool(ctx.params.get("debug"))
        if not debug:
            # h5py reports failures of object clean-up (e.g. a full disk while closing) through
            # the unraisable hook as tracebacks; the error that matters is reported once below.
            sys.unraisablehook = lambda unraisable: None
        try:
            return super().invoke(ctx)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except RobconfError as exc:
            if debug:
                traceback.print_exc()
            _fail(str(_as_flag(exc, ctx, self)), exc.exit_code)
        except typer.TyperException as exc:  # option parsing: bad usage
            where = getattr(getattr(exc, "ctx", None), "command_path", None) or "robconf"
            message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
            _fail(f"{message} ({where}; see --help)", getattr(exc, "exit_code", 2))
        except BrokenPipeError:
            raise typer.Exit(0) from None
        except KeyboardInterrupt:
            _fail("interrupted", 130)
        except OSError as exc:
            if debug:
                traceback.print_exc()
            if exc.errno in _DISK_FULL:
                _fail(f"cannot write the output file ({exc.filename or 'output'}; {_DISK_FULL[exc.errno]})", 2)
            if exc.errno in _ENVIRONMENT and exc.filename:
                # a place the file system refuses (read-only, /proc, permissions): bad usage
                _fail(f"cannot access a file ({exc.filename}; {exc.strerror})", 2)
            _fail(f"internal error: {type(exc).__name__}: {exc} (a robconf bug; run with --debug for the traceback)", 1)
        except MemoryError:
            _fail(
                "out of memory (the input needs more memory than is available, or declares far more "
                "data than it holds)",
                3,
            )
        except Exception as exc:  # an internal error: a bug in robconf, reported as such
            if debug:
                traceback.print_exc()
            _fail(f"internal error: {type(exc).__name__}: {exc} (a robconf bug; run with --debug for the traceback)", 1)


def _as_flag(exc: RobconfError, ctx: typer.Context, group: TyperGroup) -> RobconfError:
    """A library ParameterError names its parameter; on the command line, name the flag instead."""
    from robconf.exceptions import ParameterError

    if not isinstance(exc, ParameterError):
        return exc
    name = ctx.invoked_subcommand
    command = group.get_command(ctx, name) if name else None
    commands = [command] if command is not None else []
    while commands:
        cmd = commands.pop(0)
        for param in getattr(cmd, "params", []):
            if param.name == exc.param and getattr(param, "opts", None):
                flags = [o for o in param.opts if o.startswith("--")] or list(param.opts)
                return exc.renamed(flags[0] if flags[0].startswith("-") else param.opts[0].upper())
        commands.extend(getattr(cmd, "commands", {}).values())
    return exc


class _WarningLine(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return f"{record.levelname.lower()}: {_printable(record.getMessage())}"


def _log_to_stderr(verbosity: int) -> None:
    """Library log records become ``warning: ...`` lines on stderr (-v info, -vv debug)."""
    logger = logging.getLogger("robconf")
    for handler in list(logger.handlers):
        if getattr(handler, "_robconf_cli", False):
            logger.removeHandler(handler)
    handler = logging.StreamHandler(sys.stderr)
    handler._robconf_cli = True  # type: ignore[attr-defined]
    handler.setFormatter(_WarningLine())
    logger.addHandler(handler)
    logger.propagate = False
    logger.setLevel({0: logging.WARNING, 1: logging.INFO}.get(verbosity, logging.DEBUG))


app = typer.Typer(
    name="robconf",
    cls=RobconfGroup,
    help="Robot confidence and role change for physical human-robot collaboration.",
    epilog=EPILOG,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
    rich_markup_mode=None,
)


def _print_version(value: bool) -> None:
    # eager: runs while the options are parsed, before the group asks for a command
    if value:
        from robconf import __version__

        typer.echo(__version__)
        raise typer.Exit(0)


@app.callback()
def _root(
    debug: bool = typer.Option(False, "--debug", help="Show the traceback of an error."),
    version: bool = typer.Option(False, "--version", help="Print the version and exit.", is_eager=True,
                                 callback=_print_version),
    verbose: int = typer.Option(0, "--verbose", "-v", count=True,
                                help="More messages on stderr: -v progress notes, -vv details."),
) -> None:
    """Robot confidence and role change for physical human-robot collaboration."""
    _log_to_stderr(verbose)


def _register_commands() -> None:
    found = {m.name for m in pkgutil.iter_modules(_commands.__path__)}
    order = [name for name in _commands.COMMANDS if name in found]
    order += sorted(found - set(order))
    for name in order:
        importlib.import_module(f"{_commands.__name__}.{name}").register(app)


_register_commands()


_CRASH_MESSAGE = (
    b"error: robconf crashed in native code (signal %d), most likely the HDF5 library on a corrupt "
    b"input file (outputs are written atomically, none is partial; run with --debug for the C-level traceback)\n"
)
_crash_handler = None  # kept alive: the C library calls it


def _report_native_crashes() -> None:
    """Print one line and exit 3 when the HDF5 C library segfaults on a corrupt file.

    Python cannot catch a segmentation fault; a C-level handler (through ctypes) can still
    write one line with async-signal-safe calls and end the process. With ``--debug``,
    :mod:`faulthandler` prints the Python traceback instead.
    """
    global _crash_handler
    import signal

    if "--debug" in sys.argv[1:]:
        import faulthandler

        faulthandler.enable()
        return
    try:
        import ctypes
        import os

        libc = ctypes.CDLL(None)
        libc.signal.restype = ctypes.c_void_p
        libc.signal.argtypes = [ctypes.c_int, ctypes.c_void_p]

        @ctypes.CFUNCTYPE(None, ctypes.c_int)
        def on_crash(signum: int) -> None:
            os.write(2, _CRASH_MESSAGE.replace(b"%d", str(signum).encode()))
            os._exit(3)

        _crash_handler = on_crash
        for signum in (signal.SIGSEGV, signal.SIGBUS, signal.SIGFPE, signal.SIGILL):
            libc.signal(signum, ctypes.cast(on_crash, ctypes.c_void_p))
    except (OSError, AttributeError, ValueError):  # no C library to ask (not a Unix): keep the default
        pass


def main() -> None:
    """Console-script entry point."""
    _report_native_crashes()
    try:
        app(prog_name="robconf", standalone_mode=True)
    except RobconfError as exc:  # raised while parsing top-level options
        typer.echo(f"error: {_printable(str(exc))}", err=True)
        sys.exit(exc.exit_code)


if __name__ == "__main__":
    main()
