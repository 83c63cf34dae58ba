"""Run by Blender's own Python (the ``bpy`` wheel): import a painting asset (``.glb`` or USD),
show each material's base colour unlit, and render it from the front with an orthographic
camera fitted to its bounds (Cycles on the CPU, the Standard view transform, so a pixel is
the texture's sRGB value).

Usage: ``python blender_front.py ASSET OUT.png WIDTH_PX``
"""

import sys

import bpy
import mathutils

asset, out, width_px = sys.argv[-3], sys.argv[-2], int(sys.argv[-1])
bpy.ops.wm.read_factory_settings(use_empty=True)
if asset.endswith(".glb"):
    bpy.ops.import_scene.gltf(filepath=asset)
else:
    bpy.ops.wm.usd_import(filepath=asset)
scene = bpy.context.scene
meshes = [o for o in scene.objects if o.type == "MESH"]
for material in {slot.material for o in meshes for slot in o.material_slots if slot.material}:
    nodes, links = material.node_tree.nodes, material.node_tree.links
    bsdf = next(n for n in nodes if n.type == "BSDF_PRINCIPLED")
    emission = nodes.new("ShaderNodeEmission")
    base = bsdf.inputs["Base Color"]
    if base.links:
        links.new(base.links[0].from_socket, emission.inputs["Color"])
    else:
        emission.inputs["Color"].default_value = base.default_value
    output = next(n for n in nodes if n.type == "OUTPUT_MATERIAL")
    links.new(emission.outputs["Emission"], output.inputs["Surface"])
corners = [o.matrix_world @ mathutils.Vector(c) for o in meshes for c in o.bound_box]
low = [min(c[i] for c in corners) for i in range(3)]
high = [max(c[i] for c in corners) for i in range(3)]
width, height = high[0] - low[0], high[2] - low[2]
# Both importers turn the assets' +Y up into Blender's +Z up: the painting faces -Y.
camera = bpy.data.objects.new("Front", bpy.data.cameras.new("Front"))
camera.data.type = "ORTHO"
camera.data.ortho_scale = max(width, height)
camera.location = ((low[0] + high[0]) / 2, low[1] - 10 * max(width, height),
                   (low[2] + high[2]) / 2)
camera.rotation_euler = (1.5707963267948966, 0.0, 0.0)   # look along +Y, +Z up
camera.data.clip_end = 100 * max(width, height)
scene.collection.objects.link(camera)
scene.camera = camera
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 4
scene.render.resolution_x = width_px
scene.render.resolution_y = max(1, round(width_px * height / width))
scene.render.resolution_percentage = 100
scene.view_settings.view_transform = "Standard"
scene.render.image_settings.file_format = "PNG"
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
