"""The per-user folder (``<tmp>/wmr-gym-u<uid>``: the default iceoryx2 namespace and the server
logs) cannot be taken over by another user, and the server log has a working fallback.

Attacks are run as root with ``nobody`` as the other user (through ``runuser``, where the
machine allows: skipped otherwise): a squatted 0777 folder with symbolic links planted at the
names of the files the client writes, a symbolic link in place of the folder, and a file of
root's prefix planted in ``/dev/shm``. Each is refused by name, and nothing of root's is written
through them. Every client runs in a fresh interpreter with ``TMPDIR`` set to a private,
sticky folder of the test (so the real per-user folder of the machine is never touched) and a
private prefix and server name.
"""

from __future__ import annotations

import os
import pathlib
import shutil
import stat
import subprocess
import sys
import tempfile
from collections.abc import Iterator

import pytest
from ipc_helpers import OTHER, other_uid, remove_shm


needs_other_user = pytest.mark.skipif(
    os.geteuid() != 0 or shutil.which("runuser") is None or other_uid() is None,
    reason="needs root, runuser and a 'nobody' user to play the other user",
)


def _as_other(*cmd: str) -> None:
    subprocess.run(["runuser", "-u", OTHER, "--", *cmd], check=True, timeout=60)


class Tmp:
    """A private temporary folder standing in for /tmp (sticky and world-writable like it), the
    environment that makes a client use it, and the per-user folder it would have there."""

    def __init__(self) -> None:
        # short: iceoryx2's sockets live below it, and a socket path has at most 107 bytes
        self.base = pathlib.Path(tempfile.mkdtemp(prefix="wmrp", dir="/tmp"))
        os.chmod(self.base, 0o1777)
        self.prefix = f"wmrpriv{os.getpid()}_"
        self.name = f"pytest-priv-{os.getpid()}"
        self.env = {k: v for k, v in os.environ.items() if k not in ("WMR_GYM_IPC_ROOT", "XDG_RUNTIME_DIR")}
        self.env.update(TMPDIR=str(self.base), WMR_GYM_IPC_PREFIX=self.prefix, WMR_GYM_SERVER=self.name)
        self.user_dir = self.base / f"wmr-gym-u{os.getuid()}"

    def make(self, timeout_s: float = 10.0) -> subprocess.CompletedProcess[str]:
        """``gym.make`` (starting a server if none answers) and one step, in a fresh interpreter;
        prints ``stepped`` or the exception's type and message."""
        code = (
            "import gymnasium as gym, wmr_gym\n"
            "try:\n"
            f"    env = gym.make('WMR/PoseRegulation-v0', timeout_s={timeout_s})\n"
            "    env.reset(seed=0)\n"
            "    env.step(env.action_space.sample())\n"
            "    print('stepped', env.unwrapped._session.server_pid)\n"
            "except Exception as e:\n"
            "    print(type(e).__name__, e)\n"
        )
        return subprocess.run([sys.executable, "-c", code], env=self.env, capture_output=True, text=True, timeout=120)

    def cleanup(self) -> None:
        remove_shm(self.prefix)
        # a started server exits after its grace period; kill it now (it runs as this user)
        for p in pathlib.Path("/proc").iterdir():
            try:
                cmd = (p / "cmdline").read_bytes().split(b"\0")
            except OSError:
                continue
            if b"wmr_gym.server" in cmd and self.name.encode() in cmd:
                try:
                    os.kill(int(p.name), 9)
                except (ProcessLookupError, ValueError):
                    pass
        shutil.rmtree(self.base, ignore_errors=True)


@pytest.fixture
def tmp() -> Iterator[Tmp]:
    t = Tmp()
    yield t
    t.cleanup()


def _victim(tmp: Tmp) -> pathlib.Path:
    """A file of root's that an attacker would like overwritten."""
    v = tmp.base / "victim"
    v.write_text("precious\n")
    os.chmod(v, 0o600)
    return v


@needs_other_user
def test_a_squatted_folder_with_planted_links_is_refused_and_nothing_is_written_through_them(tmp: Tmp) -> None:
    victim = _victim(tmp)
    uid = other_uid()
    _as_other("mkdir", "-m", "0777", str(tmp.user_dir))
    os.chmod(tmp.user_dir, 0o777)  # whatever nobody's umask
    # links at the names a client writes: the namespace's config, temporary files named by the
    # pids to come, the server log
    d, me = tmp.user_dir, os.getpid()
    _as_other(
        "sh",
        "-c",
        f"ln -s {victim} {d}/iceoryx2.toml && ln -s {victim} {d}/{tmp.name}.log && "
        f"for i in $(seq {me} {me + 3000}); do ln -s {victim} {d}/iceoryx2.toml.$i; done",
    )
    out = tmp.make()
    msg = out.stdout + out.stderr
    assert out.stdout.startswith("ServerUnavailable") or out.stdout.startswith("ServerError"), msg
    assert f"refusing the wmr-gym folder {tmp.user_dir}" in msg, msg
    assert f"belongs to uid {uid} (mode 777)" in msg and "remove it" in msg, msg
    assert "Bad file descriptor" not in msg, msg
    assert victim.read_text() == "precious\n", "written through a planted link"
    assert not (tmp.user_dir / "iceoryx2").exists(), "a namespace was made in the squatted folder"


@needs_other_user
def test_a_symbolic_link_in_place_of_the_folder_is_refused(tmp: Tmp) -> None:
    theirs = tmp.base / "theirs"
    _as_other("mkdir", "-m", "0700", str(theirs))
    tmp.user_dir.symlink_to(theirs)
    out = tmp.make()
    msg = out.stdout + out.stderr
    assert f"refusing the wmr-gym folder {tmp.user_dir}: it is a symbolic link (to '{theirs}'" in msg, msg
    assert "Bad file descriptor" not in msg, msg
    assert os.listdir(theirs) == [], "root wrote into the other user's folder"


@needs_other_user
def test_the_own_folder_cannot_be_renamed_by_another_user_so_no_server_is_hidden(tmp: Tmp) -> None:
    first = tmp.make()
    assert first.stdout.startswith("stepped"), first.stdout + first.stderr
    st = tmp.user_dir.lstat()
    assert st.st_uid == os.geteuid() and stat.S_IMODE(st.st_mode) == 0o700, oct(st.st_mode)
    # nobody tries the hiding attack: rename the namespace away and put an empty one there
    hide = subprocess.run(
        ["runuser", "-u", OTHER, "--", "mv", str(tmp.user_dir / "iceoryx2"), str(tmp.base / "moved")],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert hide.returncode != 0, "the other user renamed root's namespace"
    again = tmp.make()
    # the same server (its grace period outlasts this test's two clients) serves the second
    assert again.stdout.split() == first.stdout.split(), again.stdout + again.stderr


#: The name iceoryx2 0.10 gives a namespace's management file, after the prefix.
GLOBAL_MGMT = "9204dd183d1c4d8e1ff592a30766ffa6765aa8b5_node.0_10_0.global_mgmt"


@needs_other_user
def test_a_file_another_user_planted_under_the_prefix_is_named_with_its_owner(tmp: Tmp) -> None:
    planted = pathlib.Path("/dev/shm") / f"{tmp.prefix}{GLOBAL_MGMT}"
    _as_other("touch", str(planted))
    os.utime(planted, (0, 0))  # older than a file in creation
    out = tmp.make(timeout_s=5.0)
    msg = out.stdout + out.stderr
    assert out.stdout.startswith("ServerUnavailable") or out.stdout.startswith("ServerError"), msg
    assert f"{planted} belongs to uid {other_uid()}, not to this user (uid 0)" in msg, msg
    assert f"rm {planted}" in msg, msg
    assert planted.stat().st_uid == other_uid() and planted.stat().st_size == 0, "root wrote into it"


def test_the_log_has_a_working_fallback_when_its_file_cannot_be_opened(tmp: Tmp) -> None:
    """The anonymous fallback log is open (it was a closed descriptor: ``Bad file
    descriptor`` at every auto-start), both when the folder is unusable and when the log file is."""
    code = (
        "import os, wmr_gym._launcher as l\n"
        "fd, path, off = l._open_log('x')\n"
        "os.write(fd, b'logged')\n"
        "print(path, l._log_since(fd, off))\n"
    )
    tmp.user_dir.mkdir(mode=0o700)
    (tmp.user_dir / "x.log").symlink_to(tmp.base / "elsewhere")  # O_NOFOLLOW refuses it
    out = subprocess.run([sys.executable, "-c", code], env=tmp.env, capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["None", "logged"], out.stdout + out.stderr
    assert not (tmp.base / "elsewhere").exists()
    os.chmod(tmp.user_dir, 0o775)  # group-writable: no log folder at all
    out = subprocess.run([sys.executable, "-c", code], env=tmp.env, capture_output=True, text=True, timeout=60)
    assert out.stdout.split() == ["None", "logged"], out.stdout + out.stderr


def test_an_own_folder_of_mode_0755_serves_and_a_group_writable_one_is_refused_by_name(tmp: Tmp) -> None:
    """A folder the user made with mode 0755 (closed to writes by others) is used;
    one that group members may write is refused with its mode and the fix, not with ``Bad
    file descriptor``."""
    tmp.user_dir.mkdir()
    os.chmod(tmp.user_dir, 0o755)
    out = tmp.make()
    assert out.stdout.startswith("stepped"), out.stdout + out.stderr
    assert (tmp.user_dir / f"{tmp.name}.log").is_file()

    tmp.cleanup()
    tmp.base.mkdir()
    os.chmod(tmp.base, 0o1777)
    tmp.user_dir.mkdir()
    os.chmod(tmp.user_dir, 0o775)
    out = tmp.make()
    msg = out.stdout + out.stderr
    assert f"refusing the wmr-gym folder {tmp.user_dir}: group or others may write it (mode 775" in msg, msg
    assert "chmod 700" in msg and "Bad file descriptor" not in msg, msg
