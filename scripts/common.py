"""Helpers shared by reference.py and compare.py (no Mitsuba needed here)."""

from __future__ import annotations

import json
import os
import tomllib

import numpy as np

# Rec. 709 / sRGB luminance weights (linear RGB).
LUM = np.array([0.2126, 0.7152, 0.0722])

SCRIPTS = os.path.dirname(os.path.abspath(__file__))


def load_probes(path: str) -> dict:
    """The probe file, with its scene path made absolute (it is relative to the file)."""
    with open(path) as f:
        spec = json.load(f)
    spec["scene"] = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(path)), spec["scene"]))
    return spec


def probe_geometry(scene_toml: str, probe: dict) -> tuple[np.ndarray, np.ndarray]:
    """Point and unit normal (lit side) of a probe given as objects[i] + (u, v)."""
    with open(scene_toml, "rb") as f:
        doc = tomllib.load(f)
    if "position" in probe:
        p = np.array(probe["position"], float)
        n = np.array(probe["normal"], float)
        return p, n / np.linalg.norm(n)
    obj = doc["objects"][probe["object"]]
    v = np.array(obj["vertices"], float)
    u, w = probe["uv"]
    if obj["type"] == "quad":
        p = (1 - u) * (1 - w) * v[0] + u * (1 - w) * v[1] + u * w * v[2] + (1 - u) * w * v[3]
    elif obj["type"] == "triangle":
        p = v[0] + u * (v[1] - v[0]) + w * (v[2] - v[0])
    else:
        raise SystemExit(f"probe {probe['name']}: objects[{probe['object']}] is a {obj['type']}; give position and normal")
    n = np.cross(v[1] - v[0], v[2] - v[0])
    return p, n / np.linalg.norm(n)


def emitter_luminance_threshold(scene_toml: str) -> float:
    """Half the smallest emitted radiance luminance (E / pi) of the scene's emitters:
    pixels of the reference above it see an emitter (masked in the 'no emitter' RMSE)."""
    with open(scene_toml, "rb") as f:
        doc = tomllib.load(f)
    lums = []
    for m in doc.get("materials", []):
        e = np.array(m.get("emission", [0, 0, 0]), float) / np.pi
        if e.max() > 0:
            lums.append(float(LUM @ e))
    return 0.5 * min(lums) if lums else float("inf")


def read_exr(path: str) -> np.ndarray:
    """Linear RGB float image (H, W, 3) from an OpenEXR file (via Mitsuba's Bitmap,
    so any EXR compression voxrad or Mitsuba writes is read)."""
    import mitsuba as mi

    if mi.variant() is None:
        mi.set_variant("scalar_rgb")
    b = mi.Bitmap(path)
    a = np.array(b, dtype=np.float64)
    if a.ndim == 2:
        a = a[:, :, None].repeat(3, axis=2)
    return a[:, :, :3]


def emitter_mask(yr: np.ndarray, threshold: float, grow: int = 1) -> np.ndarray:
    """Pixels whose reference luminance is above threshold (they see an emitter), grown
    by `grow` pixels in every direction so that the emitter's anti-aliased rim, where
    a few samples per pixel decide between 0.1 and 12, is left out too."""
    m = yr > threshold
    for _ in range(grow):
        g = m.copy()
        g[1:, :] |= m[:-1, :]
        g[:-1, :] |= m[1:, :]
        g[:, 1:] |= m[:, :-1]
        g[:, :-1] |= m[:, 1:]
        g[1:, 1:] |= m[:-1, :-1]
        g[:-1, :-1] |= m[1:, 1:]
        g[1:, :-1] |= m[:-1, 1:]
        g[:-1, 1:] |= m[1:, :-1]
        m = g
    return m


def image_errors(img: np.ndarray, ref: np.ndarray, mask_threshold: float, ref_var: np.ndarray | None = None,
                 grow: int = 3) -> dict:
    """Relative RMSE of img against ref: sqrt(mean over pixels of (v - r)^2) / mean(r),
    on the luminance (LUM weights), on each channel, and on the luminance over the
    pixels outside emitter_mask(ref luminance, mask_threshold) (emitters and their rim left out).
    With ref_var (per-pixel variance of the reference's mean, luminance), also the
    luminance RMSE with the reference's own noise subtracted in quadrature."""
    yi, yr = img @ LUM, ref @ LUM
    out = {
        "rel_rmse_lum": float(np.sqrt(np.mean((yi - yr) ** 2)) / np.mean(yr)),
        "rel_rmse_rgb": [float(np.sqrt(np.mean((img[..., c] - ref[..., c]) ** 2)) / np.mean(ref[..., c])) for c in range(3)],
    }
    m = ~emitter_mask(yr, mask_threshold, grow)
    out["rel_rmse_lum_no_emitter"] = float(np.sqrt(np.mean((yi[m] - yr[m]) ** 2)) / np.mean(yr[m]))
    out["masked_pixels"] = int((~m).sum())
    out["mask_grow_px"] = grow
    m1 = ~emitter_mask(yr, mask_threshold, 1)
    out["rel_rmse_lum_no_emitter_rim1"] = float(np.sqrt(np.mean((yi[m1] - yr[m1]) ** 2)) / np.mean(yr[m1]))
    if ref_var is not None:
        ms = np.mean((yi - yr) ** 2) - np.mean(ref_var)
        out["rel_rmse_lum_minus_ref_noise"] = float(np.sqrt(max(ms, 0.0)) / np.mean(yr))
        ms = np.mean((yi[m] - yr[m]) ** 2) - np.mean(ref_var[m])
        out["rel_rmse_lum_no_emitter_minus_ref_noise"] = float(np.sqrt(max(ms, 0.0)) / np.mean(yr[m]))
    return out
