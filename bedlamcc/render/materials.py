"""Skin and procedural clothing as Cycles node groups; one material per body part (bpy).

Each of the 24 body parts has its own material whose ``pass_index`` is ``part id + 1`` (the
Material Index pass becomes the part mask) and which holds one group node. Per sample the
group node of each part is pointed at the garment that covers it ("skin", "top", "bottom",
"shoes") and the garments' colours and patterns are set from the sampled appearance.
"""
from __future__ import annotations

import bpy

GARMENTS = ("skin", "top", "bottom", "shoes")
PATTERNS = {"plain": 0.0, "stripes": 1.0, "checker": 2.0, "noise": 3.0}
TOP_PARTS = {"spine1", "spine2", "spine3", "left_collar", "right_collar", "left_shoulder",
             "right_shoulder"}
BOTTOM_PARTS = {"pelvis", "left_hip", "right_hip", "left_knee", "right_knee"}
LOWER_LEG_PARTS = {"left_knee", "right_knee"}
SHOE_PARTS = {"left_ankle", "right_ankle", "left_foot", "right_foot"}


def _link(tree, from_socket, to_socket) -> None:
    tree.links.new(from_socket, to_socket)


def _garment_group(name: str) -> bpy.types.NodeTree:
    """Group: two colours mixed by a pattern (0 plain, 1 stripes, 2 checker, 3 noise), then
    optionally multiplied by an image on the mesh UVs (Texture = 1; node "texture") ->
    Principled BSDF. Inputs: Color A, Color B, Pattern, Scale, Roughness, Subsurface, Texture."""
    tree = bpy.data.node_groups.new(name, "ShaderNodeTree")
    tree.interface.new_socket("Shader", in_out="OUTPUT", socket_type="NodeSocketShader")
    for socket, kind in (("Color A", "NodeSocketColor"), ("Color B", "NodeSocketColor"),
                         ("Pattern", "NodeSocketFloat"), ("Scale", "NodeSocketFloat"),
                         ("Roughness", "NodeSocketFloat"), ("Subsurface", "NodeSocketFloat"),
                         ("Texture", "NodeSocketFloat")):
        tree.interface.new_socket(socket, in_out="INPUT", socket_type=kind)
    nodes = tree.nodes
    inputs, output = nodes.new("NodeGroupInput"), nodes.new("NodeGroupOutput")
    coords = nodes.new("ShaderNodeTexCoord")
    factor = _pattern_factor(tree, inputs, coords)
    mix = nodes.new("ShaderNodeMix")
    mix.data_type = "RGBA"
    _link(tree, factor, mix.inputs["Factor"])
    _link(tree, inputs.outputs["Color A"], mix.inputs["A"])
    _link(tree, inputs.outputs["Color B"], mix.inputs["B"])
    tinted = _textured(tree, inputs, coords, mix.outputs["Result"])
    bsdf = nodes.new("ShaderNodeBsdfPrincipled")
    _link(tree, tinted, bsdf.inputs["Base Color"])
    _link(tree, inputs.outputs["Roughness"], bsdf.inputs["Roughness"])
    _link(tree, inputs.outputs["Subsurface"], bsdf.inputs["Subsurface Weight"])
    bsdf.inputs["Subsurface Radius"].default_value = (0.01, 0.004, 0.002)
    _link(tree, bsdf.outputs["BSDF"], output.inputs["Shader"])
    return tree


def _textured(tree, inputs, coords, color):
    """color × (image on UVs) where input Texture is 1, color where it is 0."""
    nodes = tree.nodes
    image = nodes.new("ShaderNodeTexImage")
    image.name = "texture"
    _link(tree, coords.outputs["UV"], image.inputs["Vector"])
    product = nodes.new("ShaderNodeMix")
    product.data_type, product.blend_type = "RGBA", "MULTIPLY"
    product.inputs["Factor"].default_value = 1.0
    _link(tree, color, product.inputs["A"])
    _link(tree, image.outputs["Color"], product.inputs["B"])
    choice = nodes.new("ShaderNodeMix")
    choice.data_type = "RGBA"
    _link(tree, inputs.outputs["Texture"], choice.inputs["Factor"])
    _link(tree, color, choice.inputs["A"])
    _link(tree, product.outputs["Result"], choice.inputs["B"])
    return choice.outputs["Result"]


def _pattern_factor(tree, inputs, coords):
    """Sum over patterns of (Pattern == k) × texture_k(object coords × Scale)."""
    nodes = tree.nodes
    textures = {1.0: ("ShaderNodeTexWave", "Fac"), 2.0: ("ShaderNodeTexChecker", "Fac"),
                3.0: ("ShaderNodeTexNoise", "Fac")}
    total = None
    for code, (kind, out_name) in textures.items():
        texture = nodes.new(kind)
        _link(tree, coords.outputs["Object"], texture.inputs["Vector"])
        _link(tree, inputs.outputs["Scale"], texture.inputs["Scale"])
        selected = nodes.new("ShaderNodeMath")
        selected.operation = "COMPARE"
        _link(tree, inputs.outputs["Pattern"], selected.inputs[0])
        selected.inputs[1].default_value, selected.inputs[2].default_value = code, 0.1
        term = nodes.new("ShaderNodeMath")
        term.operation = "MULTIPLY"
        _link(tree, selected.outputs[0], term.inputs[0])
        _link(tree, texture.outputs[out_name], term.inputs[1])
        if total is None:
            total = term.outputs[0]
        else:
            add = nodes.new("ShaderNodeMath")
            _link(tree, total, add.inputs[0])
            _link(tree, term.outputs[0], add.inputs[1])
            total = add.outputs[0]
    return total


def build_part_materials(mesh: bpy.types.Mesh, part_names: tuple[str, ...]) -> dict:
    """Garment groups and one material per part, appended to ``mesh``'s slots in part order."""
    groups = {name: _garment_group(f"garment_{name}") for name in GARMENTS}
    materials = []
    for part_id, part in enumerate(part_names):
        material = bpy.data.materials.new(f"part_{part}")
        material.pass_index = part_id + 1
        tree = material.node_tree
        tree.nodes.clear()
        group_node = tree.nodes.new("ShaderNodeGroup")
        group_node.name = "garment"
        group_node.node_tree = groups["skin"]
        output = tree.nodes.new("ShaderNodeOutputMaterial")
        tree.links.new(group_node.outputs["Shader"], output.inputs["Surface"])
        mesh.materials.append(material)
        materials.append(material)
    return {"groups": groups, "materials": materials}


def garment_of_part(part: str, appearance: dict) -> str:
    """Which garment covers ``part`` for this appearance (skin when unclothed)."""
    if not appearance["clothed"]:
        return "skin"
    if part in SHOE_PARTS:
        return "shoes"
    if part in LOWER_LEG_PARTS and appearance["shorts"]:
        return "skin"
    if part in BOTTOM_PARTS:
        return "bottom"
    return "top" if part in TOP_PARTS else "skin"


def garment_settings(appearance: dict) -> dict[str, dict]:
    """Group-node input values of each garment for this appearance (linear RGB colours)."""
    def garment(color, pattern, roughness, subsurface=0.0, second=None, texture=0.0):
        return {"Color A": (*color, 1.0), "Color B": (*(second or [0.35 * c for c in color]), 1.0),
                "Pattern": PATTERNS[pattern], "Scale": appearance["pattern_scale"],
                "Roughness": roughness, "Subsurface": subsurface, "Texture": texture}

    skin = appearance["skin_color"]
    skin_texture = 1.0 if appearance.get("skin_texture") else 0.0
    return {
        "skin": garment(skin, "plain", 0.5, subsurface=0.05, second=skin, texture=skin_texture),
        "top": garment(appearance["top_color"], appearance["top_pattern"], appearance["roughness"]),
        "bottom": garment(appearance["bottom_color"], appearance["bottom_pattern"],
                          appearance["roughness"]),
        "shoes": garment(appearance["shoe_color"], "plain", 0.35),
    }


def apply_appearance(handles: dict, part_names: tuple[str, ...], appearance: dict) -> None:
    """Point each part's group node at its garment and set that garment's inputs."""
    settings = garment_settings(appearance)
    for material, part in zip(handles["materials"], part_names):
        name = garment_of_part(part, appearance)
        node = material.node_tree.nodes["garment"]
        if node.node_tree != handles["groups"][name]:
            node.node_tree = handles["groups"][name]
        for socket, value in settings[name].items():
            node.inputs[socket].default_value = value
