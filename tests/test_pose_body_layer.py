"""The body layer is differentiable in shape and 6D rotations, for both backends."""
from __future__ import annotations

import numpy as np
import pytest
import roma
import torch

from blade.geometry.rotations import rotmat_to_6d
from blade.pose.body_layer import BodyLayer, vertex_subset


@pytest.mark.parametrize("model_name", ["anny_model", "smplx_model"])
def test_gradients_reach_shape_and_rotations(model_name, request):
    model = request.getfixturevalue(model_name)
    shape = model.shape_tensor([model.sample_shape(np.random.default_rng(i))[1] for i in range(2)])
    shape.requires_grad_()
    sixd = rotmat_to_6d(roma.random_rotmat((2, 22))).requires_grad_()
    layer = BodyLayer(model, vertex_subset(len(model.vertex_part), 200))
    vertices, joints = layer.from_6d(shape, sixd)
    assert vertices.shape == (2, 200, 3) and joints.shape == (2, 22, 3)
    assert torch.all(joints[:, 0] == 0)
    (vertices.abs().mean() + joints.abs().mean()).backward()
    for grad in (shape.grad, sixd.grad):
        assert torch.isfinite(grad).all() and grad.abs().sum() > 0
    assert not any(p.requires_grad for p in model.parameters())


def test_root_rotation_turns_the_whole_body(smplx_model):
    """Turning the root by Q turns the pelvis-relative output by Q (camera-frame root)."""
    shape = torch.zeros(1, smplx_model.num_betas)
    rotations = roma.random_rotmat((1, 22)) @ torch.eye(3)
    turn = roma.random_rotmat(1)
    layer = BodyLayer(smplx_model)
    vertices, joints = layer(shape, rotations)
    turned = rotations.clone()
    turned[:, 0] = turn @ rotations[:, 0]
    vertices_t, joints_t = layer(shape, turned)
    assert torch.allclose(vertices_t, vertices @ turn.transpose(-1, -2), atol=1e-5)
    assert torch.allclose(joints_t, joints @ turn.transpose(-1, -2), atol=1e-5)


@pytest.mark.parametrize("model_name", ["anny_model", "smplx_model"])
def test_a_vertex_subset_is_exactly_those_vertices_of_the_whole_body(model_name, request):
    """Anny skins only the subset (its per-vertex tables cut for the call, then restored): the
    subset and the joints must equal the whole body's, and the next whole-body call too."""
    body_model = request.getfixturevalue(model_name)
    rng = np.random.default_rng(3)
    bodies = [body_model.sample_body(rng) for _ in range(3)]
    shape = body_model.shape_tensor([b.shape for b in bodies])
    rotations = roma.rotvec_to_rotmat(torch.tensor(np.stack([b.pose for b in bodies]), dtype=torch.float32))
    index = torch.as_tensor(vertex_subset(len(body_model.vertex_part), 97))
    with torch.no_grad():
        whole, joints = body_model.pose_rotmat(shape, rotations)
        part, part_joints = body_model.pose_rotmat(shape, rotations, index)
        again, _ = body_model.pose_rotmat(shape, rotations)
    assert part.shape == (3, len(index), 3)
    assert torch.allclose(part, whole[:, index], atol=1e-6) and torch.allclose(part_joints, joints, atol=1e-6)
    assert torch.equal(again, whole)
