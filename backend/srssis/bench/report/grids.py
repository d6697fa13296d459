"""Fig. 9-like image grids: the reference and each method across the top, each method's FLIP error
map (magma) under it, captioned with its PSNR and mean FLIP."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from srssis.bench.report.markdown import fmt

GRID_DPI = 100
PANEL_INCHES = 2.6  # width of one grid panel
CAPTION_INCHES = 0.42  # the caption band above each panel
TITLE_INCHES = 0.35
GAP_INCHES = 0.06  # between neighbouring panels


def as_display(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image, np.float32)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"expected an HxWx3 image, not {image.shape}")
    return np.clip(image, 0.0, 1.0)


def error_map(reference: np.ndarray, image: np.ndarray, flip: tuple[float, np.ndarray] | None = None) -> tuple[np.ndarray, float]:
    """LDR FLIP of a display-referred image against the reference: (magma map as uint8 HxWx3, mean).
    `flip`: the (mean, map) of srssis.bench.metrics.flip when it was already computed."""
    from matplotlib import colormaps

    from srssis.bench.metrics import flip as flip_of

    ref, test = as_display(reference), as_display(image)
    if ref.shape != test.shape:
        raise ValueError(f"images differ in shape: {ref.shape} vs {test.shape}")
    mean, values = flip if flip is not None else flip_of(ref, test)
    magma = colormaps["magma"](np.clip(np.asarray(values, np.float64).reshape(ref.shape[:2]), 0, 1))[..., :3]
    return (magma * 255 + 0.5).astype(np.uint8), float(mean)


def grid_size(n_methods: int, height: int, width: int, title: str = "") -> tuple[float, float]:
    """The grid's figure size in inches: (1 + n) panels across, two rows of panel plus caption."""
    panel_h = (PANEL_INCHES - GAP_INCHES) * height / width
    return PANEL_INCHES * (n_methods + 1), 2 * (panel_h + CAPTION_INCHES) + (TITLE_INCHES if title else 0.0)


def image_grid(images: dict[str, np.ndarray], reference: np.ndarray, path: Path, title: str = "",
               flips: dict[str, tuple[float, np.ndarray]] | None = None) -> None:
    """A Fig. 9-like grid PNG: the reference then each method across the top, each method's FLIP
    error map under it, captioned with its name, PSNR and mean FLIP; a FLIP colour bar under the
    reference. Images are display-referred floats in [0, 1], HxWx3, row 0 at the top. `flips`:
    each method's (mean, map) from srssis.bench.metrics.flip, where the caller already has them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors

    from srssis.bench.metrics import psnr

    ref = as_display(reference)
    h, w = ref.shape[:2]
    fig_w, fig_h = grid_size(len(images), h, w, title)
    panel_h = (PANEL_INCHES - GAP_INCHES) * h / w
    fig = plt.figure(figsize=(fig_w, fig_h), dpi=GRID_DPI)
    top = fig_h - (TITLE_INCHES if title else 0.0)
    if title:
        fig.text(0.5, 1 - 0.5 * TITLE_INCHES / fig_h, title, ha="center", va="center", fontsize=10, weight="bold")

    def box(col: int, row: int, caption: str, height: float = 1.0, width: float = 1.0):
        """The axes of grid cell (col, row), `height` and `width` of it centred, the caption above
        the cell."""
        y = top - (row + 1) * (panel_h + CAPTION_INCHES)
        inner_w = (PANEL_INCHES - GAP_INCHES) * width
        x = col * PANEL_INCHES + (PANEL_INCHES - inner_w) / 2
        ax = fig.add_axes((x / fig_w, (y + panel_h * (1 - height) / 2) / fig_h, inner_w / fig_w, panel_h * height / fig_h))
        fig.text((col + 0.5) * PANEL_INCHES / fig_w, (y + panel_h + 0.5 * CAPTION_INCHES) / fig_h, caption,
                 ha="center", va="center", fontsize=8, linespacing=1.2)
        return ax

    def picture(col: int, row: int, image: np.ndarray, caption: str) -> None:
        ax = box(col, row, caption)
        ax.imshow(image, interpolation="antialiased")
        ax.set_axis_off()

    picture(0, 0, ref, "reference")
    bar = box(0, 1, "FLIP error", height=min(0.12, 0.15 / panel_h), width=0.75)
    fig.colorbar(cm.ScalarMappable(norm=colors.Normalize(0, 1), cmap="magma"), cax=bar, orientation="horizontal")
    bar.tick_params(labelsize=7)
    for col, (name, image) in enumerate(images.items(), start=1):
        test = as_display(image)
        magma, mean = error_map(ref, test, (flips or {}).get(name))
        picture(col, 0, test, name)
        picture(col, 1, magma, f"{name}\nPSNR {fmt(psnr(ref, test), 2)} dB · FLIP {fmt(mean, 3)}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # JPEG for .jpg paths: a grid of noisy images is megabytes as PNG; the figures come from the arrays
    extra = {"pil_kwargs": {"quality": 90}} if path.suffix.lower() in (".jpg", ".jpeg") else {}
    fig.savefig(path, dpi=GRID_DPI, **extra)
    plt.close(fig)
