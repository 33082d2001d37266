"""Writing frames: GIF (Pillow), PNG frames, MP4 (ffmpeg, where one is installed)."""

from __future__ import annotations

import secrets
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from bvphys.errors import BvphysError
from bvphys.io.files import atomic_open, check_target, check_writable_dir

Frame = NDArray[np.uint8]


def output_kind(path: Path) -> str:
    """``gif``, ``mp4`` or ``frames`` (a directory: a path ending in / or without suffix)."""
    text = str(path)
    if text.endswith(("/", "\\")) or path.is_dir():
        return "frames"
    suffix = path.suffix.lower()
    if suffix in (".gif", ".mp4"):
        return suffix[1:]
    if suffix == "":
        return "frames"
    raise BvphysError(f"unknown output extension {suffix!r}; use .gif, .mp4 or a directory/")


def save_gif(frames: Sequence[Frame], path: Path, fps: float) -> None:
    from PIL import Image

    images = [Image.fromarray(f) for f in frames]
    with atomic_open(path, "wb") as fh:
        images[0].save(
            fh,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=max(1, int(round(1000 / fps))),
            loop=0,
        )


def save_frames(frames: Sequence[Frame], directory: Path) -> list[Path]:
    from PIL import Image

    check_writable_dir(directory)
    paths = []
    for i, f in enumerate(frames):
        p = directory / f"frame_{i:05d}.png"
        with atomic_open(p, "wb") as fh:
            Image.fromarray(f).save(fh, format="PNG")
        paths.append(p)
    return paths


def ffmpeg_executable() -> str | None:
    """An ffmpeg binary: on PATH, or the one shipped by ``imageio-ffmpeg``."""
    exe = shutil.which("ffmpeg")
    if exe:
        return exe
    try:
        import imageio_ffmpeg

        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except Exception:  # noqa: BLE001 - not installed or no binary
        return None


def save_mp4(frames: Sequence[Frame], path: Path, fps: float) -> None:
    exe = ffmpeg_executable()
    if exe is None:
        raise BvphysError(
            "MP4 needs an ffmpeg encoder, and none is installed: install ffmpeg "
            "or `pip install imageio-ffmpeg`, or write a .gif instead"
        )
    check_target(path)
    h, w, _ = frames[0].shape
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    cmd = [
        exe,
        "-y",
        "-loglevel",
        "error",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{w}x{h}",
        "-r",
        f"{fps}",
        "-i",
        "-",
        "-pix_fmt",
        "yuv420p",
        "-vf",
        "pad=ceil(iw/2)*2:ceil(ih/2)*2",
        "-f",
        "mp4",
        str(tmp),
    ]
    proc = subprocess.run(cmd, input=b"".join(f.tobytes() for f in frames), capture_output=True)
    if proc.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise BvphysError(f"ffmpeg failed: {proc.stderr.decode(errors='replace').strip()[:200]}")
    tmp.replace(path)


def write_video(frames: Sequence[Frame], out: Path, fps: float) -> str:
    """Write ``frames`` to ``out`` by its kind; returns a one-line description."""
    kind = output_kind(out)
    if kind == "gif":
        save_gif(frames, out, fps)
    elif kind == "mp4":
        save_mp4(frames, out, fps)
    else:
        save_frames(frames, out)
    return f"{len(frames)} frames -> {out} ({kind})"
