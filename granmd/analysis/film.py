"""Films written one frame at a time, so memory holds one frame however long the film.

:class:`Mp4Stream` pipes raw RGBA frames to ffmpeg (H.264, yuv420p, which every player reads).
:class:`GifStream` writes a GIF itself: Pillow's ``save(save_all=True)`` (and matplotlib's
``PillowWriter``, which uses it) keeps every frame until the end. Here the first frame fixes a global 256-colour palette (its median-cut
quantisation; the colour bar drawn in every frame puts the whole colour map into it), every frame
is quantised to that palette and appended with Pillow's GIF frame encoder
(``PIL.GifImagePlugin.getheader``/``getdata``), and the trailer is written on close.
GIF89a: https://www.w3.org/Graphics/GIF/spec-gif89a.txt
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
from PIL import GifImagePlugin, Image


class GifStream:
    """Write ``frames_per_second`` frames a second of RGB(A) arrays to the GIF at ``path``."""

    def __init__(self, path: str | Path, frames_per_second: float):
        self.path = Path(path)
        self.duration_ms = max(int(round(1000.0 / frames_per_second)), 20)
        self._fh = open(self.path, "wb")
        self._palette_image: Image.Image | None = None
        self.frames = 0

    def __enter__(self) -> "GifStream":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def add(self, rgb: np.ndarray) -> None:
        """Append one frame (uint8 array [height, width, 3 or 4])."""
        image = Image.fromarray(np.ascontiguousarray(rgb[..., :3]))
        if self._palette_image is None:
            self._palette_image = image.quantize(256, method=Image.Quantize.MEDIANCUT)
            header, _ = GifImagePlugin.getheader(self._palette_image,
                                                 info={"loop": 0, "optimize": False})
            for chunk in header:
                self._fh.write(chunk)
            self.size = image.size
        elif image.size != self.size:
            raise ValueError("every frame of a GIF must have the size of the first")
        frame = image.quantize(palette=self._palette_image, dither=Image.Dither.NONE)
        for chunk in GifImagePlugin.getdata(frame, duration=self.duration_ms, disposal=1):
            self._fh.write(chunk)
        self.frames += 1

    def close(self) -> None:
        if not self._fh.closed:
            self._fh.write(b";")
            self._fh.close()


def ffmpeg_path() -> str | None:
    """The ffmpeg executable matplotlib would use, or the one on PATH; None when absent."""
    import matplotlib

    configured = matplotlib.rcParams.get("animation.ffmpeg_path", "ffmpeg")
    return shutil.which(configured) or shutil.which("ffmpeg")


class Mp4Stream:
    """Pipe ``frames_per_second`` RGB(A) frames a second to ffmpeg, writing the MP4 ``path``."""

    def __init__(self, path: str | Path, frames_per_second: float):
        self.path = Path(path)
        self.frames_per_second = frames_per_second
        self._proc: subprocess.Popen | None = None
        self.frames = 0

    def __enter__(self) -> "Mp4Stream":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def add(self, rgb: np.ndarray) -> None:
        """Append one frame (uint8 array [height, width, 4]; even width and height)."""
        rgba = np.ascontiguousarray(rgb if rgb.shape[2] == 4 else np.dstack(
            [rgb, np.full(rgb.shape[:2], 255, np.uint8)]))
        if self._proc is None:
            height, width = rgba.shape[:2]
            self.size = (width, height)
            command = [ffmpeg_path() or "ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo",
                       "-pix_fmt", "rgba", "-s", f"{width}x{height}",
                       "-r", f"{self.frames_per_second:g}", "-i", "-", "-an",
                       "-vcodec", "libx264", "-pix_fmt", "yuv420p", "-f", "mp4", str(self.path)]
            self._proc = subprocess.Popen(command, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        elif rgba.shape[1::-1] != self.size:
            raise ValueError("every frame of a film must have the size of the first")
        self._proc.stdin.write(rgba.tobytes())
        self.frames += 1

    def close(self) -> None:
        if self._proc is not None and self._proc.stdin and not self._proc.stdin.closed:
            self._proc.stdin.close()
            err = self._proc.stderr.read().decode(errors="replace").strip()
            if self._proc.wait() != 0:
                raise RuntimeError(f"ffmpeg failed: {err.splitlines()[-1] if err else 'no message'}")
