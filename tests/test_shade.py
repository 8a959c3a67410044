"""The shaded mesh of the overlays: the pixels of the person mask, lit by its light."""
import numpy as np
import trimesh

from bedlamcc.raster import rasterize_mask
from bedlamcc.shade import AMBIENT, LIGHT_DIRECTION, MESH_COLOUR, blend_over, shade_mesh

K = np.array([[120.0, 0, 63.5], [0, 120.0, 63.5], [0, 0, 1]])


def sphere(centre=(0.0, 0.0, 1.0), radius=0.3):
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=radius)
    return np.asarray(mesh.vertices) + np.asarray(centre), np.asarray(mesh.faces)


def test_it_covers_the_person_mask_and_is_brightest_where_the_surface_faces_the_light():
    vertices, faces = sphere()
    rgb, covered = shade_mesh(vertices, faces, K, 128, 128)
    assert np.array_equal(covered, rasterize_mask(vertices, faces, K, 128, 128))
    assert (rgb[~covered] == 0).all()
    brightness = rgb[..., 2]
    # the sphere point whose normal is the light direction projects to the brightest pixel
    light = np.asarray(LIGHT_DIRECTION) / np.linalg.norm(LIGHT_DIRECTION)
    point = np.array([0.0, 0.0, 1.0]) + 0.3 * light
    u, v = (K @ point)[:2] / point[2]
    row, col = np.unravel_index(np.argmax(brightness), brightness.shape)
    assert abs(col - u) <= 3 and abs(row - v) <= 3
    assert brightness.max() > 0.97 * MESH_COLOUR[2]
    assert brightness[covered].min() >= AMBIENT * MESH_COLOUR[2] - 1e-9  # the unlit side keeps the ambient


def test_the_winding_of_the_faces_does_not_change_the_shading():
    vertices, faces = sphere()
    outward, _ = shade_mesh(vertices, faces, K, 96, 96)
    inward, _ = shade_mesh(vertices, faces[:, ::-1], K, 96, 96)
    assert np.allclose(outward, inward)


def test_blend_keeps_the_photo_off_the_mesh_and_mixes_on_it():
    photo = np.full((4, 4, 3), 200, np.uint8)
    rgb = np.zeros((4, 4, 3))
    covered = np.zeros((4, 4), bool)
    covered[1, 2] = True
    out = blend_over(photo, rgb, covered, opacity=0.75)
    assert np.allclose(out[~covered], 200 / 255)
    assert np.allclose(out[1, 2], 0.25 * 200 / 255)
