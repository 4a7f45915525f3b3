"""The ``hbm-core`` command: the parser and exit codes (``app``), one module per command, and the
shared parts (parameter options, the output folder and its lock, progress, signals, CSV writing).

Imports: anything in hbm_core, and ``fmu_src`` (build-fmu, run); nothing imports it.
"""


def main(argv=None):
    """The console script (``hbm_core.cli:main``). The command's modules (numpy, the parser) are imported
    here, after the signal handlers: Ctrl-C or SIGTERM during those start-up imports ends the command as
    one during its work does (one line, exit 130 or 143), not with a traceback or silently."""
    from .signals import _install_signals, _interrupted, _signalled
    import signal
    _signalled.clear()
    old = _install_signals()
    try:
        from .app import main as run
    except KeyboardInterrupt as exc:
        return _interrupted(exc)
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
    return run(argv)


def console():
    """The ``hbm-core`` program (``python -m hbm_core.cli`` too): :func:`main` in a process of its own, which
    may therefore be ended promptly after an interrupt (signals.exit_promptly)."""
    from .signals import CONSOLE
    CONSOLE.append(True)
    return main()
