"""What the agent sees: RGB, disparity and an overlay of every mask, centre and vector found."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ppsframework.representation import HandRep, ObjectRep
from ppsframework.senses import Senses


def _scaled(img: np.ndarray, k: int) -> np.ndarray:
    return np.kron(img, np.ones((k, k, 1), dtype=img.dtype)) if img.ndim == 3 else np.kron(img, np.ones((k, k)))


def disparity_image(disparity: np.ndarray) -> np.ndarray:
    """Disparity as a colour image (turbo map; invalid pixels black)."""
    import matplotlib

    ok = np.isfinite(disparity)
    out = np.zeros((*disparity.shape, 3), np.uint8)
    if ok.any():
        lo, hi = np.nanpercentile(disparity[ok], [1, 99])
        x = np.clip((disparity - lo) / max(hi - lo, 1e-9), 0, 1)
        rgb = matplotlib.colormaps["turbo"](np.nan_to_num(x))[..., :3]
        out = (rgb * 255).astype(np.uint8)
        out[~ok] = 0
    return out


def overlay_figure(senses: Senses, hand: HandRep | None, objects: list[ObjectRep], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    axes[0].imshow(senses.rgb)
    axes[0].set_title("RGB")
    im = axes[1].imshow(senses.disparity, cmap="turbo")
    axes[1].set_title("disparity (larger = nearer)")
    fig.colorbar(im, ax=axes[1], fraction=0.04)
    ax = axes[2]
    ax.imshow((senses.rgb * 0.45).astype(np.uint8))
    if hand is not None:
        over = np.zeros((*hand.hand.shape, 4))
        over[hand.hand] = [1, 0.1, 0.1, 0.6]
        over[hand.palm] = [1, 1, 0, 0.9]
        ax.imshow(over)
        ax.plot(*hand.c_palm[:2], "o", color="yellow", ms=5)
        ax.plot(*hand.c_hand[:2], "s", color="red", ms=4)
        ax.annotate("", xy=hand.c_palm[:2] + 3 * hand.g[:2], xytext=hand.c_hand[:2],
                    arrowprops=dict(arrowstyle="->", color="white"))
    for o in objects:
        over = np.zeros((*o.mask.shape, 4))
        over[o.mask] = [0.2, 1, 1, 0.6]
        ax.imshow(over)
        ax.plot(*o.centre[:2], "+", color="white", ms=7)
        ax.annotate("", xy=o.centre[:2] + o.o[:2] / 2, xytext=o.centre[:2] - o.o[:2] / 2,
                    arrowprops=dict(arrowstyle="->", color="cyan"))
        ax.text(o.centre[0] + 3, o.centre[1], o.label, color="white", fontsize=7)
    ax.set_title("palm (yellow), hand (red), objects (cyan), g and o")
    for a in axes:
        a.set_xticks([])
        a.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def describe(senses: Senses, hand: HandRep | None, objects: list[ObjectRep]) -> dict:
    def r(x):
        return [round(float(v), 4) for v in np.asarray(x).ravel()]

    out = {"q": r(senses.q), "aperture": round(senses.aperture, 4), "beam_broken": senses.beam_broken,
           "valid_depth_fraction": round(float(np.isfinite(senses.disparity).mean()), 4)}
    if hand is None:
        out["hand"] = None
    else:
        out["hand"] = {"palm_px": int(hand.palm.sum()), "hand_px": int(hand.hand.sum()),
                       "D_palm": r(hand.d_palm), "D_hand": r(hand.d_hand),
                       "c_palm": r(hand.c_palm), "c_hand": r(hand.c_hand), "g": r(hand.g)}
    out["objects"] = [{"label": o.label, "px": int(o.mask.sum()), "D": r(o.d_range),
                       "c": r(o.centre), "o": r(o.o)} for o in objects]
    return out


def write_look(out_dir: Path, senses: Senses, hand, objects) -> dict:
    import cv2

    out_dir.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out_dir / "rgb.png"), cv2.cvtColor(_scaled(senses.rgb, 4), cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(out_dir / "disparity.png"),
                cv2.cvtColor(_scaled(disparity_image(senses.disparity), 4), cv2.COLOR_RGB2BGR))
    overlay_figure(senses, hand, objects, out_dir / "overlay.png")
    info = describe(senses, hand, objects)
    (out_dir / "look.json").write_text(json.dumps(info, indent=2))
    return info
