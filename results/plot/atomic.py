"""Atomic writes for the plot scripts, as lib/io/atomic_write does for ffr: a temporary file in
the same folder (a unique name, so parallel make jobs never share one), flushed to disk, then
renamed over the target. An interrupted or failed script leaves the previous file and no
temporary one."""
import contextlib
import os
import tempfile


@contextlib.contextmanager
def open_atomic(path, mode="w", **kwargs):
    """A file object for `path` that replaces it only when the block ends without an exception."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".tmp.", dir=folder)
    try:
        with os.fdopen(fd, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:  # KeyboardInterrupt (SIGINT) too: remove the temporary file
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path, text):
    with open_atomic(path) as f:
        f.write(text)
