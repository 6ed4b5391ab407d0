"""Image model to a ready meshfree model (issue #13): a label stack -> VoxelModel
(labels, fibre field, voxel cells, neighbour grid, RK shape functions at the
nodes, SCNI smoothed gradients), pattern-cached path against the per-node path
in the same run.

Stack: 256 x 256 x 40 voxels of 0.05 x 0.05 x 0.25 cm (--quick: 64 x 64 x 10):
a tapered elliptic muscle belly (label 1, ~2 x 10^5 voxels) with an aponeurosis
sheet (label 2), a bone hole (label 4, not nodes) and background (0); a pennate
fibre field. The stack is written to and read from a .npy file (the "read" step;
image formats are myoscale.imaging's). d = 2 (VoxelModel's default), box cubic
supports, linear basis, 2 x 2 Gauss points per face.

Goal: ready model in <= 10 s wall and <= 2 GB peak RSS. The per-node path
(RKApproximation.shape_functions at the nodes + smoothed_gradients(patterns=False))
runs afterwards on the same model; the ratio is per-node / pattern time for the
shape functions + SCNI, and the results are compared (max |difference| relative
to the largest entry, must be <= 1e-13).

Measured 2026-12-17 23:06 UTC (branch h13h-work: branch-free candidate filter,
uninitialised result buffers, int32 pattern indices), 2 shared cores, load 12
(`python -m bench voxel_model`): 207,800 nodes (204,434 muscle), 1,297 node
patterns, 18,629 SCNI patterns; ready in 8.19 s wall / 3.75 s CPU (model 0.97 s,
shape functions 1.54 s, SCNI 5.65 s wall), peak RSS 1,564 MB when ready (the
process peak, 3.74 GB, comes from the per-node reference afterwards); per-node
path 40.0 s wall / 17.5 s CPU = 5.6x wall, 5.4x CPU; differences 2.3e-14 (shape
functions) and 2.8e-14 (SCNI). Goal (<= 10 s, <= 2 GB) met under that load.
"""
from __future__ import annotations

import os
import tempfile

import numpy as np

import myoscale.meshfree as mf
from myoscale.model import VoxelModel

from .bench_meshfree import _Clock, _rss_mb


def label_stack(shape, spacing):
    """Tapered elliptic belly (1), an oblique aponeurosis sheet (2), a bone hole (4)."""
    nx, ny, nz = shape
    x = (np.arange(nx) - nx / 2 + 0.5)[:, None, None] / (nx / 2)
    y = (np.arange(ny) - ny / 2 + 0.5)[None, :, None] / (ny / 2)
    z = (np.arange(nz) + 0.5)[None, None, :] / nz
    taper = 0.85 + 0.3 * np.sin(np.pi * z)                  # widest at mid-length
    rx, ry = 0.34 * taper, 0.28 * taper
    belly = (x / rx) ** 2 + (y / ry) ** 2 <= 1.0
    lab = np.zeros(shape, dtype=np.uint8)
    lab[belly] = 1
    sheet = belly & (np.abs(y - 0.3 * x - 0.05) < 1.0 / ny)  # one voxel thick, oblique
    lab[sheet] = 2
    lab[((x + 0.12) / 0.05) ** 2 + ((y + 0.05) / 0.06) ** 2 <= np.ones_like(z)] = 4  # bone hole through the belly
    fib = np.zeros(shape + (3,))
    pennation = np.where(y > 0.3 * x + 0.05, 0.35, -0.35)   # bipennate about the sheet
    fib[..., 1] = np.sin(pennation)
    fib[..., 2] = np.cos(pennation)
    fib[lab != 1] = 0.0
    return lab, fib


def _max_rel_difference(fast, slow):
    scale = max(abs(g).max() for g in slow)
    return float(max(abs(a - b).max() for a, b in zip(fast, slow)) / scale)


def voxel_model(quick: bool) -> dict:
    shape = (64, 64, 10) if quick else (256, 256, 40)
    spacing = (0.05, 0.05, 0.25)
    lab, fib = label_stack(shape, spacing)
    tissues = {1: "muscle", 2: "aponeurosis", 4: "bone", 0: "background"}
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "labels.npy")
        np.save(path, lab)
        del lab
        rss0 = _rss_mb()
        clk = {}
        with _Clock() as clk["read"]:
            labels = np.load(path)
        with _Clock() as clk["model"]:  # labels, tissues, fibres, voxel cells, boundary sets
            vm = VoxelModel(labels, spacing, tissues, fib)
        with _Clock() as clk["neighbours"]:
            rk = vm.rk
        with _Clock() as clk["shape_functions"]:
            sf = vm.shape_functions
        with _Clock() as clk["scni"]:
            sg = vm.gradients
    rss_ready = _rss_mb()
    ready_wall = sum(c.wall for c in clk.values())
    ready_cpu = sum(c.cpu for c in clk.values())
    # the landed per-node path on the same nodes and cells
    with _Clock() as t_sf:
        sf_ref = rk.shape_functions(vm.nodes)
    with _Clock() as t_sg:
        sg_ref = mf.smoothed_gradients(rk, vm.cells, patterns=False)
    diff_sf = _max_rel_difference([sf.psi] + sf.grad, [sf_ref.psi] + sf_ref.grad)
    diff_sg = _max_rel_difference(sg.grad, sg_ref.grad)
    pattern_wall = clk["shape_functions"].wall + clk["scni"].wall
    pattern_cpu = clk["shape_functions"].cpu + clk["scni"].cpu
    figures = {
        "voxels": int(np.prod(shape)), "nodes": vm.n_nodes, "muscle_nodes": int((vm.labels == 1).sum()),
        "face_points": int(vm.cells.weights.size), "scni_patterns": sg.patterns, "node_patterns": sf.patterns,
        "ready_wall_s": ready_wall, "ready_cpu_s": ready_cpu,
        **{f"wall_{k}_s": v.wall for k, v in clk.items()}, **{f"cpu_{k}_s": v.cpu for k, v in clk.items()},
        "per_node_wall_s": t_sf.wall + t_sg.wall, "per_node_cpu_s": t_sf.cpu + t_sg.cpu,
        "pattern_wall_s": pattern_wall, "pattern_cpu_s": pattern_cpu,
        "scni_entries": int(sg.grad[0].nnz), "shape_function_entries": int(sf.psi.nnz),
        "max_rel_difference_shape_functions": diff_sf, "max_rel_difference_scni": diff_sg,
        "peak_rss_mb_ready": rss_ready, "rss_mb_before": rss0,
        "rss_bytes_per_node_ready": (rss_ready - rss0) * 1024 ** 2 / vm.n_nodes,
        "goal_ready_wall_s": 10.0, "goal_peak_rss_mb": 2048.0,
    }
    if diff_sf > 1e-13 or diff_sg > 1e-13:
        raise AssertionError(f"pattern-cached results differ from the per-node path: {diff_sf}, {diff_sg}")
    return {"figures": figures,
            "ratios": {"per_node_vs_pattern_wall": (t_sf.wall + t_sg.wall) / pattern_wall,
                       "per_node_vs_pattern_cpu": (t_sf.cpu + t_sg.cpu) / pattern_cpu},
            "notes": "label stack -> VoxelModel ready (read .npy, labels, fibres, voxel cells, boundary sets, "
                     "neighbour grid, Psi + grad Psi at the nodes, SCNI gradients), pattern-cached, all threads; "
                     "the ratio is the landed per-node path / pattern path for shape functions + SCNI on the same "
                     "model in the same run; peak_rss_mb_ready is the process peak before the per-node path"}


BENCHMARKS = {"voxel_model": voxel_model}
