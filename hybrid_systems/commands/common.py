"""What every command shares: the exit codes and the output folder check (light:
the command line imports this module to start)."""

from pathlib import Path

from hybrid_systems.errors import HybridSystemsError

__all__ = ["EXIT_OK", "EXIT_INTERNAL", "EXIT_BAD_INPUT", "EXIT_RUN_FAILED", "EXIT_INTERRUPTED",
           "OutputFolderError", "writable_folder"]

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_RUN_FAILED = 0, 1, 2, 3
# 128 + SIGINT, the shell's convention for Ctrl-C.
EXIT_INTERRUPTED = 130


class OutputFolderError(HybridSystemsError, PermissionError):
    """The output folder cannot be created or written."""


def writable_folder(path):
    """Creates ``path`` and checks that files can be written into it (exit 2 if not)."""
    path = Path(path)
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".hybrid_sim_write_check"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise OutputFolderError(f"cannot write results into {path}: "
                                f"{exc.strerror or exc}; choose another folder with --out") from exc
    return path
