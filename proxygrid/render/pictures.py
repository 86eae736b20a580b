"""Writing rendered pictures: image paths, PNG files and copies, the frame label, movies.

Every file is written atomically (a temporary file in the target's folder, renamed when complete)
with the usual permissions. PIL (pyvista's own dependency), pyvista and imageio are imported by the
functions that use them.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Sequence

import numpy as np

from ..io.atomic import write_atomic_path
from .._errors import ProxygridError

__all__ = ["FrameLabel", "copy_png", "frame_path", "image_targets", "save_png", "text_color", "write_movie"]


def frame_path(out_dir: Path, name: str, number: int) -> Path:
    """``out_dir/<name>.0001.png`` (four digits at least)."""
    return Path(out_dir) / f"{name}.{number:04d}.png"


def image_targets(out_dir: str | os.PathLike, name: str, numbers: Sequence[int],
                  paths: Sequence[str | os.PathLike] | None, overwrite: bool) -> list[Path]:
    """The image files of frames ``numbers``, their folders made.

    ``paths`` (one per frame) or `frame_path` in ``out_dir``; ProxygridError when their number is
    wrong, or when one exists and not ``overwrite`` (checked before any folder is made).
    """
    if paths is not None:
        targets = [Path(p) for p in paths]
        if len(targets) != len(numbers):
            raise ProxygridError(f"paths: {len(targets)} given for {len(numbers)} frames")
    else:
        targets = [frame_path(Path(out_dir), name, k) for k in numbers]
    if not overwrite:
        for t in targets:
            if t.exists():
                raise ProxygridError(f"{t}: exists (pass overwrite=True, or --overwrite, to replace it)")
    for folder in dict.fromkeys(t.parent for t in targets):
        folder.mkdir(parents=True, exist_ok=True)
    return targets


def save_png(image: np.ndarray, target: Path) -> None:
    """Write an (h, w, 3) uint8 image as PNG."""
    from PIL import Image

    with write_atomic_path(target) as tmp:
        Image.fromarray(image).save(tmp, format="PNG", compress_level=1)


def copy_png(source: Path, target: Path) -> None:
    """Copy the image ``source`` to ``target``."""
    with write_atomic_path(target) as tmp:
        shutil.copyfile(source, tmp)


def text_color(background: str) -> str:
    """"black" on a light ``background`` color, "white" on a dark one."""
    import pyvista as pv

    r, g, b = pv.Color(background).float_rgb
    return "black" if 0.299 * r + 0.587 * g + 0.114 * b > 0.5 else "white"


class FrameLabel:
    """The frame number in the upper left corner, drawn onto the picture (so an unchanged frame
    needs no render for its new number).

    Parameters
    ----------
    color : str
        A color pyvista knows.
    height : int
        The picture's height, pixels (the text is a thirtieth of it).
    """

    def __init__(self, color: str, height: int) -> None:
        import pyvista as pv
        from PIL import ImageFont

        self.color = tuple(pv.Color(color).int_rgb)
        self.size = max(8, round(height / 30))
        self.font = ImageFont.load_default(size=self.size)

    def draw(self, picture: np.ndarray, text: str) -> np.ndarray:
        """A copy of the (h, w, 3) ``picture`` with ``text`` on it."""
        from PIL import Image, ImageDraw

        image = Image.fromarray(picture)
        ImageDraw.Draw(image).text((self.size // 2, self.size // 3), text, fill=self.color, font=self.font)
        return np.asarray(image)


def write_movie(images: Sequence[str | os.PathLike], path: str | os.PathLike, fps: float = 24) -> Path:
    """Join PNG images into a GIF or MP4 (needs imageio; MP4 also imageio-ffmpeg).

    Install them with ``python -m pip install -e ".[movie]"``. Written atomically.

    Returns
    -------
    Path
        The movie.

    Raises
    ------
    ProxygridError
        Another suffix, no images, or imageio (or for MP4 ffmpeg) missing.
    """
    target = Path(path)
    suffix = target.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ProxygridError(f"{target}: a movie must end in .gif or .mp4")
    try:
        import imageio.v3 as iio
    except ImportError:
        raise ProxygridError(
            f"{target}: writing a movie needs imageio: python -m pip install -e \".[movie]\" (or pip install imageio"
            + (" imageio-ffmpeg)" if suffix == ".mp4" else ")")
        ) from None
    frames = [iio.imread(p) for p in images]
    if not frames:
        raise ProxygridError(f"{target}: no images to join")
    target.parent.mkdir(parents=True, exist_ok=True)
    with write_atomic_path(target) as tmp:
        if suffix == ".gif":
            iio.imwrite(tmp, np.stack(frames), duration=1000.0 / fps, loop=0)
        else:
            _write_mp4(iio, tmp, np.stack(frames), fps, target)
    return target


def _write_mp4(iio, tmp: str, frames: np.ndarray, fps: float, target: Path) -> None:
    """MP4 with pyav's libx264, else imageio-ffmpeg."""
    try:
        iio.imwrite(tmp, frames, fps=fps, codec="libx264", plugin="pyav")
    except Exception:
        try:
            iio.imwrite(tmp, frames, fps=fps, plugin="FFMPEG")
        except Exception as err:
            raise ProxygridError(
                f"{target}: writing MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg): {err}"
            ) from None
