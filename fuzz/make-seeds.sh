#!/usr/bin/env bash
# Builds the fuzz seeds in fuzz/seeds/<target>/: small meshes cut from ../shared/meshes (when that
# folder is beside the checkout), hand-made OBJ/glTF/GLB, scenes from scenes/ with `--set`
# pieces, small PNGs, turntable command lines, frames on disk (sidecar, PNG or EXR image, depth
# EXR) and pattern layers files from scenes/ cut to small sizes. Every seed stays well under
# 20 KB so libFuzzer mutates it quickly.
set -euo pipefail
cd "$(dirname "$0")"
exec python3 - "$@" <<'PY'
import base64, json, os, struct, zlib

SHARED = "../../shared/meshes"
OUT = "seeds"
for t in ("obj", "gltf", "scene", "image", "sequence", "resume", "layers"):
    os.makedirs(f"{OUT}/{t}", exist_ok=True)

def write(target, name, data):
    if isinstance(data, str):
        data = data.encode()
    with open(f"{OUT}/{target}/{name}", "wb") as f:
        f.write(data)
    print(f"{OUT}/{target}/{name}: {len(data)} bytes")

# --- meshes ---------------------------------------------------------------------------------
def suzanne_cut(limit=60):
    """The faces of suzanne.obj whose corners are all among its first `limit` vertices."""
    path = f"{SHARED}/suzanne.obj"
    if not os.path.exists(path):
        return None
    vs, ns, faces = [], [], []
    for line in open(path):
        p = line.split()
        if not p:
            continue
        if p[0] == "v":
            vs.append(tuple(map(float, p[1:4])))
        elif p[0] == "vn":
            ns.append(tuple(map(float, p[1:4])))
        elif p[0] == "f":
            idx = [int(c.split("/")[0]) - 1 for c in p[1:]]
            if all(i < limit for i in idx):
                faces.append(idx)
    used = sorted({i for f in faces for i in f})
    remap = {old: new for new, old in enumerate(used)}
    tris = [[remap[f[0]], remap[f[k]], remap[f[k + 1]]] for f in faces for k in range(1, len(f) - 1)]
    return [vs[i] for i in used], [ns[i] for i in used], tris

# A tetrahedron, so the hand-made seeds need nothing from ../shared.
TETRA = ([(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)], None, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])

def obj_text(mesh, groups=("left", "right")):
    vs, ns, tris = mesh
    out = ["# cut for fuzzing", "mtllib seed.mtl"]
    out += [f"v {x:.4f} {y:.4f} {z:.4f}" for x, y, z in vs]
    if ns:
        out += [f"vn {x:.4f} {y:.4f} {z:.4f}" for x, y, z in ns]
    half = len(tris) // 2
    for g, chunk in zip(groups, (tris[:half], tris[half:])):
        out += [f"g {g}", f"usemtl {g}"]
        for t in chunk:
            if ns:
                out.append("f " + " ".join(f"{i + 1}//{i + 1}" for i in t))
            else:
                out.append("f " + " ".join(str(i + 1) for i in t))
    return "\n".join(out) + "\n"

def gltf_parts(mesh, texture=False):
    """The JSON and binary buffer of a glTF holding `mesh` under a two-node hierarchy."""
    vs, ns, tris = mesh
    pos = b"".join(struct.pack("<3f", *v) for v in vs)
    idx = b"".join(struct.pack("<3H", *t) for t in tris)
    idx += b"\0" * (-len(idx) % 4)
    buf = pos + idx
    views = [{"buffer": 0, "byteOffset": 0, "byteLength": len(pos)},
             {"buffer": 0, "byteOffset": len(pos), "byteLength": 6 * len(tris)}]
    lo = [min(v[k] for v in vs) for k in range(3)]
    hi = [max(v[k] for v in vs) for k in range(3)]
    accessors = [{"bufferView": 0, "componentType": 5126, "count": len(vs), "type": "VEC3", "min": lo, "max": hi},
                 {"bufferView": 1, "componentType": 5123, "count": 3 * len(tris), "type": "SCALAR"}]
    attributes = {"POSITION": 0}
    if ns:
        nrm = b"".join(struct.pack("<3f", *n) for n in ns)
        views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(nrm)})
        accessors.append({"bufferView": 2, "componentType": 5126, "count": len(ns), "type": "VEC3"})
        attributes["NORMAL"] = 2
        buf += nrm
    material = {"pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.5, 0.4, 1.0]}}
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
           "nodes": [{"children": [1], "matrix": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.1, 0, 0, 1]},
                     {"mesh": 0, "rotation": [0, 0.3826834, 0, 0.9238795], "scale": [2, 2, 2], "name": "child"}],
           "meshes": [{"name": "seed", "primitives": [{"attributes": attributes, "indices": 1, "material": 0}]}],
           "materials": [material], "buffers": [{"byteLength": len(buf)}],
           "bufferViews": views, "accessors": accessors}
    if texture:
        uv = b"".join(struct.pack("<2f", v[0] % 1, v[1] % 1) for v in vs)
        views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(uv)})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5126, "count": len(vs), "type": "VEC2"})
        attributes["TEXCOORD_0"] = len(accessors) - 1
        buf += uv
        doc["buffers"][0]["byteLength"] = len(buf)
        doc["images"] = [{"uri": "data:image/png;base64," + base64.b64encode(png(2, 2, 2, b"\xff\x00\x00\xff\x00\xff\x00\xff\x00\x00\xff\xff\xff\xff\xff\xff")).decode()}]
        doc["textures"] = [{"source": 0}]
        material["pbrMetallicRoughness"]["baseColorTexture"] = {"index": 0}
    return doc, buf

def glb(doc, buf):
    js = json.dumps(doc, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    buf += b"\0" * (-len(buf) % 4)
    body = struct.pack("<II", len(js), 0x4E4F534A) + js + struct.pack("<II", len(buf), 0x004E4942) + buf
    return b"glTF" + struct.pack("<II", 2, 12 + len(body)) + body

def gltf_embedded(doc, buf):
    doc = json.loads(json.dumps(doc))
    doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(buf).decode()
    return json.dumps(doc, indent=1)

# --- images ---------------------------------------------------------------------------------
def png(width, height, color_type, pixels, depth=8):
    """A PNG of raw rows (filter 0); colour type 0 grey, 2 RGB, 4 grey+alpha, 6 RGBA."""
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[color_type]
    stride = width * channels * depth // 8
    rows = b"".join(b"\0" + pixels[y * stride:(y + 1) * stride] for y in range(height))
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    ihdr = struct.pack(">IIBBBBB", width, height, depth, color_type, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b"")

def exr(width, height, channels):
    """An uncompressed scanline OpenEXR of 32-bit float `channels`, every sample 0.5."""
    def attr(name, kind, value):
        return name.encode() + b"\0" + kind.encode() + b"\0" + struct.pack("<i", len(value)) + value
    chlist = b"".join(c.encode() + b"\0" + struct.pack("<iB3xii", 2, 0, 1, 1) for c in sorted(channels)) + b"\0"
    window = struct.pack("<4i", 0, 0, width - 1, height - 1)
    header = (b"\x76\x2f\x31\x01" + struct.pack("<i", 2)
              + attr("channels", "chlist", chlist) + attr("compression", "compression", b"\0")
              + attr("dataWindow", "box2i", window) + attr("displayWindow", "box2i", window)
              + attr("lineOrder", "lineOrder", b"\0") + attr("pixelAspectRatio", "float", struct.pack("<f", 1))
              + attr("screenWindowCenter", "v2f", struct.pack("<2f", 0, 0))
              + attr("screenWindowWidth", "float", struct.pack("<f", 1)) + b"\0")
    row = struct.pack("<%df" % (width * len(channels)), *([0.5] * width * len(channels)))
    start = len(header) + 8 * height
    offsets = b"".join(struct.pack("<Q", start + y * (8 + len(row))) for y in range(height))
    lines = b"".join(struct.pack("<ii", y, len(row)) + row for y in range(height))
    return header + offsets + lines

# --- write ----------------------------------------------------------------------------------
meshes = {"tetra": TETRA}
cut = suzanne_cut()
if cut:
    meshes["suzanne-cut"] = cut
else:
    print(f"{SHARED} not found: only the hand-made mesh seeds")
for name, mesh in meshes.items():
    write("obj", f"{name}.obj", obj_text(mesh))
    doc, buf = gltf_parts(mesh, texture=(name == "tetra"))
    write("gltf", f"{name}.glb", glb(doc, buf))
    write("gltf", f"{name}.gltf", gltf_embedded(doc, buf))
write("obj", "quads-uv-negative.obj",
      "o plate\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "f -4/-4 -3/-3 -2/-2 -1/-1\no cap\nv 0 0 1 1 0 0\nv 1 0 1 0 1 0\nv 0 1 1 0 0 1\nf 5 6 7\n")

portrait = open("../scenes/portrait.toml", "rb").read()
write("scene", "portrait-sets.toml", portrait + b"\0camera.fov=24\0layer.skin-base.size=0.009\0lighting.preset=short")
write("scene", "small.toml", """seed = 3
width = 64
height = 80
palette = "1887"
[camera]
azimuth = 10
fov = 30
position = [0.0, 0.0, 0.9]
target = [0.0, 0.0, 0.0]
[[mesh]]
builtin = "head"
rotate = [0, 15, 0]
scale = 1.2
[lighting]
preset = "studio"
exposure = 1.1
[[lighting.light]]
direction = [0.3, 0.5, 1.0]
color = [1.0, 0.9, 0.8]
intensity = 0.5
size = 4
[canvas]
background_size = 12
weave = 0.3
[[layer]]
name = "skin"
parts = ["skin"]
amount = 500
size = 0.01
color = "field"
field_colors = ["#aa5533", "#cc8844"]
[[layer.density]]
box = { centre = [0, 0, 0.1], size = [0.1, 0.1, 0.1] }
scale = 0.8
[[layer.mask]]
sphere = { centre = [0, 0, 0.1], radius = 0.05 }
falloff = 0.01
[[layer.mask]]
curvature = "convex"
radius = 0.02
[[guide]]
around = [0.03, 0.0, 0.08]
radius = 0.02
""" + "\0seed=9\0layer.skin.amount=800")

gen = open("../brushes/general-1.png", "rb").read() + open("../brushes/general-1.height.png", "rb").read()
write("image", "general-1-with-height.png", gen)
write("image", "grey-4x4.png", png(4, 4, 0, bytes(range(0, 256, 16))))
write("image", "rgba-3x2.png", png(3, 2, 6, bytes([0, 0, 0, 0, 255, 255, 255, 128, 10, 20, 30, 255] * 2)))
write("image", "grey16-2x2.png", png(2, 2, 0, struct.pack(">4H", 0, 1000, 40000, 65535), depth=16))
write("image", "grey-alpha-with-height.png", png(2, 3, 4, bytes([200, 255, 0, 0] * 3)) + png(2, 3, 0, bytes([0, 64, 128, 192, 255, 30])))

# --- turntable command lines ------------------------------------------------------------------
def flags(*pieces):
    return b"\0".join(p.encode() if isinstance(p, str) else p for p in pieces)
write("sequence", "pngs-aovs.txt", flags("-o=head.####.png", "--frames=72", "--range=1..12", "--aov=depth,stroke-id,base"))
write("sequence", "exr-single.txt", flags("-o=head.###.exr", "--frames=36", "--range=1..12", "--aov=all", "--aov-file=single", "--linear"))
write("sequence", "camera-gif.txt", flags("-o=t#.png", "--frames=9", "--camera", "--axis=z", "--fps=12", "--gif=head.gif", "--resume"))
write("sequence", "last-frames.txt", flags("-o=a..####.png", "--frames=10000", "--range=9990..10000", "--depth=16", "--width=64",
                                          "--height=80", "--seed=3", "--palette=1889", "--up=z", "--show=flow"))
write("sequence", "portrait-turntable.txt", flags(portrait + b"\n[turntable]\nframes = 24\naxis = \"y\"\nfps = 12\n",
                                                 "-o=p.##.png", "--set=turntable.camera=true", "--range=5"))

# --- frames on disk, for --resume -----------------------------------------------------------
def frame_on_disk(frame, size, present, sidecar, image, depth):
    sidecar = json.dumps(sidecar, separators=(",", ":")).encode()
    return (bytes([frame, size[0], size[1], present]) + struct.pack("<H", len(sidecar)) + sidecar
            + struct.pack("<H", len(image)) + image + depth)
def sidecar(frame, size, image_name, digest="$DIGEST", files=None):
    return {"width": size[0], "height": size[1], "view": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, -2, 0, 0, 0, 1],
            "near": 1.5, "far": 2.5, "seed": 0, "strokes_drawn": 10, "strokes_visible": 8,
            "files": files or {image_name: "$IMAGE", "frame.depth.exr": "$DEPTH"},
            "sequence": {"frame": frame, "frames": 72, "angle": 5.0 * (frame - 1), "scene_hash": digest}}
size = (16, 12)
rgb = png(size[0], size[1], 2, bytes(range(256)) * 2 + bytes(size[0] * size[1] * 3 - 512))
depth = exr(size[0], size[1], ["Z"])
write("resume", "current-png.bin", frame_on_disk(7, size, 0b0111, sidecar(7, size, "frame.png"), rgb, depth))
write("resume", "current-exr.bin", frame_on_disk(1, size, 0b1111, sidecar(1, size, "frame.exr"), exr(*size, ["B", "G", "R"]), depth))
write("resume", "stale-digest.bin", frame_on_disk(7, size, 0b0111, sidecar(7, size, "frame.png", digest="fedcba9876543210"), rgb, depth))
write("resume", "truncated-png-own-sum.bin", frame_on_disk(3, size, 0b0111, sidecar(3, size, "frame.png"), rgb[:len(rgb) // 2], depth))
write("resume", "no-image.bin", frame_on_disk(2, size, 0b0101, sidecar(2, size, "frame.png"), b"", depth))
write("resume", "literal-sums.bin", frame_on_disk(5, (4, 4), 0b0111, sidecar(5, (4, 4), "frame.png",
      files={"frame.png": "0000000000000000", "frame.depth.exr": "0000000000000000"}), png(4, 4, 0, bytes(16)), exr(4, 4, ["Z"])))

# --- pattern layers files -------------------------------------------------------------------
def small_layers(path, size=(48, 40), amount_scale=0.01, maps="map.png"):
    """A layers file of scenes/ at `size`, its strokes scaled by `amount_scale`, its maps `maps`."""
    out = []
    for line in open(path):
        key = line.split("=")[0].strip()
        if key == "size":
            line = f"size = [{size[0]}, {size[1]}]\n"
        elif key == "amount":
            line = f"amount = {max(1, int(int(line.split('=')[1]) * amount_scale))}\n"
        elif key in ("color", "flow", "mask") and '"' in line and "#" not in line:
            line = f'{key} = "{maps}"\n'
        out.append(line)
    return "".join(out).encode()
ramp = png(8, 8, 2, bytes(v for y in range(8) for x in range(8) for v in (x * 32, y * 32, 128)))
write("layers", "plane-3-layers-small.toml", small_layers("../scenes/plane-3-layers.toml", (48, 48)) + b"\0" + ramp)
write("layers", "plane-1-layer.toml", open("../scenes/plane-1-layer.toml", "rb").read())
write("layers", "lee-small-uniform.toml", small_layers("../scenes/lee-pattern.toml", (32, 32), 0.002).replace(b'"map.png"', b"[1.0, 0.3]"))
write("layers", "png-brush.toml", b"""size = [24, 24]
seed = 2
[displacement]
levels = [0.2, 0.8, 2.0]
output = [1.0, 0.0]
normal_strength = 8.0
[[layer]]
color = "#aa5533"
flow = [0.0, 1.0]
brush = "map.png"
use_mask = false
amount = 30
stroke_size = 0.3
\0""" + png(8, 4, 0, bytes(range(0, 256, 8))))
PY
