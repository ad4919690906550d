"""Every file read and output path: one-line ConfigErrors naming the file or option."""

from __future__ import annotations

import argparse
import os
import re
import threading
from pathlib import Path

import pytest

from sumoshield import inputs
from sumoshield.errors import ConfigError


def test_read_text_refuses_non_utf8(tmp_path: Path) -> None:
    f = tmp_path / "s.toml"
    f.write_bytes(b'network = "x"\n\xff\xfe')
    with pytest.raises(
        ConfigError,
        match=re.escape(f"Scenario file {f} is not UTF-8 text (byte 0xff at offset 14)."),
    ):
        inputs.read_text(f, "Scenario file")


def test_read_text_refuses_directory_and_missing(tmp_path: Path) -> None:
    with pytest.raises(
        ConfigError, match=re.escape(f"Sweep file {tmp_path} is a directory; a file is required.")
    ):
        inputs.read_text(tmp_path, "Sweep file")
    with pytest.raises(
        ConfigError, match=re.escape(f"Sweep file {tmp_path / 'no'} does not exist.")
    ):
        inputs.read_text(tmp_path / "no", "Sweep file")


def test_read_toml_names_the_file(tmp_path: Path) -> None:
    f = tmp_path / "bad.toml"
    f.write_text("a = [")
    with pytest.raises(ConfigError, match=re.escape("Shield spec bad.toml is not valid TOML: ")):
        inputs.read_toml(f, "Shield spec")


def test_parse_file_wraps_parser_errors(tmp_path: Path) -> None:
    f = tmp_path / "net.xml"
    f.write_text("x")

    def parse(path: Path) -> None:
        raise ValueError("not\nxml")

    with pytest.raises(
        ConfigError, match=re.escape(f"Network file {f} must be a SUMO network (not xml).")
    ):
        inputs.parse_file(f, "Network file", parse, "a SUMO network")


def test_output_path_below_a_file_is_refused(tmp_path: Path) -> None:
    readme = tmp_path / "README.md"
    readme.write_text("x")
    with pytest.raises(
        ConfigError,
        match=re.escape(
            f"The --out path {readme / 'x.npz'} needs {readme} to be a folder, but it is a file; "
            "choose another path."
        ),
    ):
        inputs.check_output_path(readme / "x.npz", "--out path")
    with pytest.raises(
        ConfigError,
        match=re.escape(f"The --out path {tmp_path} is a directory; a file path is required."),
    ):
        inputs.check_output_path(tmp_path, "--out path")
    assert inputs.check_output_path(tmp_path / "new" / "deeper" / "x.npz", "--out path")
    assert not (tmp_path / "new").exists()  # checking creates nothing


def test_make_dir_refuses_a_file(tmp_path: Path) -> None:
    (tmp_path / "runs").write_text("")
    with pytest.raises(ConfigError, match=re.escape("but it is a file")):
        inputs.make_dir(tmp_path / "runs", "sweep results folder")
    assert inputs.make_dir(tmp_path / "a" / "b", "x").is_dir()


@pytest.mark.parametrize("text", ["inf", "-inf", "nan", "0", "-1", "1e400", "x", "2e6"])
def test_memory_refuses_non_finite_and_out_of_range(text: str) -> None:
    with pytest.raises(
        argparse.ArgumentTypeError, match=re.escape("must be a number in (0, 1048576] GiB")
    ):
        inputs.memory_bytes(text)


def test_memory_accepts_fractions() -> None:
    assert inputs.memory_bytes("0.5") == 2**29


@pytest.mark.parametrize("text", ["-1", "13", "1.5", "", "99999999999999999999"])
def test_int_in_bounds(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=re.escape("must be an int in [0, 12]")):
        inputs.int_in(0, 12)(text)
    assert inputs.int_in(0, 12)(" 12") == 12


def test_one_line_escapes_line_breaks() -> None:
    assert inputs.one_line("spec \x1e\n\u2028x.toml") == "spec \\x1e\\n\\u2028x.toml"
    assert len(inputs.one_line("a\rb\x85c").splitlines()) == 1


@pytest.mark.parametrize("text", ["tcp://10.0.0.5:8786", "localhost:8786", "tls://[::1]:1"])
def test_scheduler_address_accepts(text: str) -> None:
    assert inputs.scheduler_address(text) == text


@pytest.mark.parametrize("text", ["", "nonsense", "tcp://host", "http://h:1", "h:99999", "h: 1"])
def test_scheduler_address_refuses(text: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=re.escape("must be a scheduler address")):
        inputs.scheduler_address(text)


def test_a_name_with_a_nul_character_is_refused_in_one_line() -> None:
    """Python raises ValueError, not OSError, for such a name (the fuzzer found
    ``synth ... --out '\\x00'`` escaping as a traceback)."""
    with pytest.raises(ConfigError, match="NUL character"):
        inputs.check_output_path(Path("\0"), "--out path")
    with pytest.raises(ConfigError, match="NUL character"):
        inputs.write_atomically(Path("a\0b"), lambda p: p.write_text("x"))


def test_output_path_that_is_not_a_regular_file_is_refused(tmp_path: Path) -> None:
    """The atomic write renames over the path: a device must never be replaced."""
    for device in (Path("/dev/null"), Path("/dev/full")):
        if not device.exists():
            continue
        with pytest.raises(ConfigError, match="is not a regular file"):
            inputs.check_output_path(device, "--out path")
        with pytest.raises(ConfigError, match="not a regular file"):
            inputs.write_atomically(device, lambda p: p.write_text("x"))
        assert device.is_char_device()
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(ConfigError, match="is not a regular file"):
        inputs.check_output_path(fifo, "--out path")
    regular = tmp_path / "x.npz"
    regular.write_text("old")
    assert inputs.check_output_path(regular, "--out path") == regular


def test_two_threads_writing_one_path_at_once_each_publish_a_whole_file(tmp_path: Path) -> None:
    """A second writer (a thread of the same process: a Dask worker with two threads)
    writes the whole path while the first is halfway through its temporary file: both
    succeed, and the file is the first writer's, whole (it renamed last)."""
    path = tmp_path / "shield.npz"
    other: list[Path | BaseException] = []

    def second() -> None:
        try:
            other.append(inputs.write_atomically(path, lambda p: p.write_text("b" * 2000)))
        except BaseException as exc:
            other.append(exc)

    def first(tmp: Path) -> None:
        with tmp.open("w") as fh:
            fh.write("a" * 1000)
            fh.flush()
            thread = threading.Thread(target=second)
            thread.start()
            thread.join()
            fh.write("a" * 1000)

    assert inputs.write_atomically(path, first) == path
    assert other == [path]
    assert path.read_text() == "a" * 2000
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_make_dir_names_the_folder_and_the_file_it_is_for(tmp_path: Path) -> None:
    """Issue 22: "The folder of SUMO output /proc/nope/fcd.xml /proc/nope cannot be created"."""
    (tmp_path / "f").write_text("")
    with pytest.raises(ConfigError, match=re.escape(
        f"The SUMO output path {tmp_path / 'f' / 'd' / 'x.xml'} needs {tmp_path / 'f'} to be a "
        "folder"
    )):  # fmt: skip
        inputs.make_dir(tmp_path / "f" / "d", "SUMO output", of=tmp_path / "f" / "d" / "x.xml")


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="procfs")
def test_a_folder_where_nothing_can_be_created_is_refused_up_front() -> None:
    """As root, access() says /proc is writable; a probe file says it is not."""
    with pytest.raises(ConfigError, match=re.escape(
        "The --out path /proc/nope/x.npz cannot be written (in /proc: "
    )):  # fmt: skip
        inputs.check_output_path(Path("/proc/nope/x.npz"), "--out path")
