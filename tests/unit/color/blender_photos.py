# Renders a registered photo set of a textured OBJ with Blender (Cycles, headless), so that the
# colour bake is tested on photos that our own ray caster did not make (issue 17):
#   blender -b --python-exit-code 1 -P blender_photos.py -- OBJ TEXTURE SHOTS.json OUT_DIR
# SHOTS.json: {"cameras": <Patina JSON v1 cameras, no lens distortion>,
#              "shots": [{"gain": [r, g, b], "occluder": null | {"centre": [x, y, z], "radius": r}}]}
# The surface emits its texture times the shot's gain (linear), so a vertex's true colour is the
# texture at its UV whatever the view; the occluder is a red sphere that is not in the OBJ. Output:
# OUT_DIR/<image>.png, 8-bit sRGB (view transform "Standard"), one per camera.
import json
import os
import sys

import bpy
import mathutils

argv = sys.argv[sys.argv.index("--") + 1:]
obj_path, texture_path, shots_path, out_dir = argv
with open(shots_path) as f:
    spec = json.load(f)

bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.engine = "CYCLES"
scene.cycles.device = "CPU"
scene.cycles.samples = 16
scene.cycles.use_denoising = False
scene.cycles.max_bounces = 0
scene.view_settings.view_transform = "Standard"
scene.view_settings.look = "None"
scene.view_settings.exposure = 0
scene.view_settings.gamma = 1
scene.render.image_settings.file_format = "PNG"
scene.render.image_settings.color_mode = "RGB"
scene.render.image_settings.color_depth = "8"
scene.render.resolution_percentage = 100
scene.render.pixel_aspect_x = scene.render.pixel_aspect_y = 1
world = bpy.data.worlds.new("world")
scene.world = world
world.use_nodes = True
world.node_tree.nodes["Background"].inputs[0].default_value = (0.04, 0.05, 0.06, 1)

# The OBJ read here (v, vt, f v/vt[/vn]) in its own coordinates: Blender's importer would turn a
# y-up file into z-up, and the cameras are in the file's frame.
positions, uvs, faces, face_uvs = [], [], [], []
with open(obj_path) as f:
    for line in f:
        parts = line.split()
        if not parts:
            continue
        if parts[0] == "v":
            positions.append(tuple(float(x) for x in parts[1:4]))
        elif parts[0] == "vt":
            uvs.append((float(parts[1]), float(parts[2])))
        elif parts[0] == "f":
            corners = [p.split("/") for p in parts[1:]]
            faces.append([int(c[0]) - 1 for c in corners])
            face_uvs.append([int(c[1]) - 1 for c in corners])
mesh = bpy.data.meshes.new("scan")
mesh.from_pydata(positions, [], faces)
uv_layer = mesh.uv_layers.new(name="uv")
for poly, corner_uvs in zip(mesh.polygons, face_uvs):
    for loop_index, uv_index in zip(poly.loop_indices, corner_uvs):
        uv_layer.data[loop_index].uv = uvs[uv_index]
scan = bpy.data.objects.new("scan", mesh)
scene.collection.objects.link(scan)

material = bpy.data.materials.new("albedo")
material.use_nodes = True
nodes, links = material.node_tree.nodes, material.node_tree.links
nodes.clear()
texture = nodes.new("ShaderNodeTexImage")
texture.image = bpy.data.images.load(texture_path)
texture.interpolation = "Linear"
gain = nodes.new("ShaderNodeMixRGB")
gain.blend_type = "MULTIPLY"
gain.inputs[0].default_value = 1.0
emission = nodes.new("ShaderNodeEmission")
output = nodes.new("ShaderNodeOutputMaterial")
links.new(texture.outputs["Color"], gain.inputs[1])
links.new(gain.outputs["Color"], emission.inputs["Color"])
links.new(emission.outputs["Emission"], output.inputs["Surface"])
mesh.materials.append(material)

red = bpy.data.materials.new("occluder")
red.use_nodes = True
red.node_tree.nodes.clear()
red_emission = red.node_tree.nodes.new("ShaderNodeEmission")
red_emission.inputs["Color"].default_value = (0.85, 0.08, 0.05, 1)
red_output = red.node_tree.nodes.new("ShaderNodeOutputMaterial")
red.node_tree.links.new(red_emission.outputs["Emission"], red_output.inputs["Surface"])

camera_data = bpy.data.cameras.new("camera")
camera = bpy.data.objects.new("camera", camera_data)
scene.collection.objects.link(camera)
scene.camera = camera

for cam, shot in zip(spec["cameras"], spec["shots"]):
    w, h = cam["width"], cam["height"]
    scene.render.resolution_x, scene.render.resolution_y = w, h
    camera_data.sensor_fit = "HORIZONTAL" if w >= h else "VERTICAL"
    camera_data.sensor_width = camera_data.sensor_height = 36.0
    camera_data.lens = cam["fx"] * 36.0 / max(w, h)
    # Principal point: Blender shifts in units of the larger image side, y up.
    camera_data.shift_x = (w / 2 - cam["cx"]) / max(w, h)
    camera_data.shift_y = (cam["cy"] - h / 2) / max(w, h)
    r = mathutils.Matrix(cam["R"])
    t = mathutils.Vector(cam["t"])
    centre = -(r.transposed() @ t)
    # Patina / OpenCV camera axes (x right, y down, z forward) to Blender's (x right, y up, -z forward).
    axes = mathutils.Matrix((r[0], -r[1], -r[2])).transposed()
    camera.matrix_world = mathutils.Matrix.Translation(centre) @ axes.to_4x4()
    gain.inputs[2].default_value = (*shot["gain"], 1)
    occluder = None
    if shot.get("occluder"):
        bpy.ops.mesh.primitive_uv_sphere_add(radius=shot["occluder"]["radius"], location=shot["occluder"]["centre"],
                                             segments=48, ring_count=24)
        occluder = bpy.context.active_object
        occluder.data.materials.append(red)
    scene.render.filepath = os.path.join(out_dir, cam["image"])
    bpy.ops.render.render(write_still=True)
    if occluder is not None:
        bpy.data.objects.remove(occluder, do_unlink=True)
