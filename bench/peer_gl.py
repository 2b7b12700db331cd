"""The peer: per-pixel Phong of the same triangles with SPEC 3's lighting equation, as a GLSL fragment
shader on Mesa's llvmpipe (OpenGL 4.5 core through EGL, driven by moderngl)."""

from __future__ import annotations

import numpy as np

MAX_LIGHTS = 16
MAX_MATERIALS = 8

VERTEX = """
#version 330
uniform mat4 world_to_clip;
in vec3 position;
in vec3 normal;
in float material;
out vec3 v_position;
out vec3 v_normal;
flat out int v_material;
void main() {
    v_position = position;
    v_normal = normal;
    v_material = int(material + 0.5);
    gl_Position = world_to_clip * vec4(position, 1.0);
}
"""

FRAGMENT = """
#version 330
const int MAX_LIGHTS = %(lights)d;
const int MAX_MATERIALS = %(materials)d;
uniform int light_count;
uniform int light_type[MAX_LIGHTS];        // 0 point, 1 spot, 2 sun
uniform vec3 light_position[MAX_LIGHTS];
uniform vec3 light_axis[MAX_LIGHTS];       // sun: towards the light; spot: unit spot direction
uniform vec3 light_ambient[MAX_LIGHTS];
uniform vec3 light_diffuse[MAX_LIGHTS];
uniform vec3 light_specular[MAX_LIGHTS];
uniform vec3 light_attenuation[MAX_LIGHTS];
uniform float light_cos_cutoff[MAX_LIGHTS];  // -2: no cone
uniform float light_exponent[MAX_LIGHTS];
uniform vec3 mat_ambient[MAX_MATERIALS];
uniform vec3 mat_diffuse[MAX_MATERIALS];
uniform vec3 mat_specular[MAX_MATERIALS];
uniform vec3 mat_emission[MAX_MATERIALS];
uniform float mat_shininess[MAX_MATERIALS];
uniform vec3 global_ambient;
uniform vec3 eye;
uniform vec3 view_axis;
uniform int orthographic;
in vec3 v_position;
in vec3 v_normal;
flat in int v_material;
out vec4 colour;
void main() {
    vec3 N = normalize(v_normal);
    vec3 V = orthographic == 1 ? view_axis : normalize(eye - v_position);
    vec3 M = 2.0 * N * dot(N, V) - V;
    int m = v_material;
    vec3 sum = mat_emission[m] + mat_ambient[m] * global_ambient;
    for (int i = 0; i < light_count; ++i) {
        vec3 L;
        float att = 1.0;
        if (light_type[i] == 2) {
            L = light_axis[i];
        } else {
            vec3 d = light_position[i] - v_position;
            float dist = length(d);
            L = d / dist;
            vec3 k = light_attenuation[i];
            att = 1.0 / (k.x + k.y * dist + k.z * dist * dist);
        }
        float spot = 1.0;
        if (light_cos_cutoff[i] > -1.5) {
            float c = -dot(L, light_axis[i]);
            spot = c >= light_cos_cutoff[i] ? pow(max(c, 0.0), light_exponent[i]) : 0.0;
        }
        float ndotl = dot(N, L);
        float diff = max(ndotl, 0.0);
        float spec = ndotl > 0.0 ? pow(max(dot(M, L), 0.0), mat_shininess[m]) : 0.0;
        sum += att * spot * (mat_ambient[m] * light_ambient[i] + mat_diffuse[m] * light_diffuse[i] * diff
                             + mat_specular[m] * light_specular[i] * spec);
    }
    colour = vec4(clamp(sum, 0.0, 1.0), 1.0);
}
""" % {"lights": MAX_LIGHTS, "materials": MAX_MATERIALS}


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


class GLPeer:
    """One EGL context; `load(scene)` uploads a scene, `render()` draws it, `image()` reads it back."""

    def __init__(self):
        import moderngl

        self.moderngl = moderngl
        self.ctx = moderngl.create_standalone_context(backend="egl")
        self.renderer = self.ctx.info["GL_RENDERER"]
        self.program = self.ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
        self.vao = self.fbo = None

    def load(self, scene: dict) -> None:
        cam = scene["camera"]
        width, height = cam["width"], cam["height"]
        corners = np.asarray(scene["triangles"], np.float32)
        normals = np.asarray(scene["normals"], np.float32).copy()
        face = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]).astype(np.float64)
        face /= np.maximum(np.linalg.norm(face, axis=-1, keepdims=True), 1e-30)
        zero = ~normals.any(axis=-1)  # a zero corner normal means the face normal (SPEC 7)
        normals[zero] = np.broadcast_to(face[:, None, :], normals.shape)[zero]
        tris, normals = corners.reshape(-1, 3), normals.reshape(-1, 3)
        material = np.repeat(np.asarray(scene["material"], np.float32), 3)
        data = np.concatenate([tris, normals, material[:, None]], axis=1).astype(np.float32)
        self.vbo = self.ctx.buffer(data.tobytes())
        self.vao = self.ctx.vertex_array(self.program, [(self.vbo, "3f 3f 1f", "position", "normal", "material")])
        self.fbo = self.ctx.framebuffer(color_attachments=[self.ctx.renderbuffer((width, height), 4, dtype="f4")],
                                        depth_attachment=self.ctx.depth_renderbuffer((width, height)))
        self.size = (width, height)
        world_to_clip = np.asarray(cam["projection"], float) @ np.asarray(cam["world_to_camera"], float)
        self.program["world_to_clip"].write(world_to_clip.T.astype(np.float32).tobytes())  # column-major
        camera_to_world = np.linalg.inv(np.asarray(cam["world_to_camera"], float))
        self.program["eye"].value = tuple(camera_to_world[:3, 3])
        self.program["view_axis"].value = tuple(_unit(camera_to_world[:3, 2]))
        self.program["orthographic"].value = int(np.array_equal(np.asarray(cam["projection"])[3], [0, 0, 0, 1]))
        self.program["global_ambient"].value = tuple(scene.get("ambient", (0.2, 0.2, 0.2)))
        self._set_materials(scene["materials"])
        self.set_lights(scene.get("lights", []))

    def _array(self, name, values):
        self.program[name].value = values if len(values) > 1 else values[0]

    def _set_materials(self, materials):
        if len(materials) > MAX_MATERIALS:
            raise ValueError(f"the peer takes at most {MAX_MATERIALS} materials")
        defaults = {"ambient": (0.2, 0.2, 0.2), "diffuse": (0.8, 0.8, 0.8), "specular": (0, 0, 0), "emission": (0, 0, 0)}
        padded = list(materials) + [{}] * (MAX_MATERIALS - len(materials))
        for key, default in defaults.items():
            self.program[f"mat_{key}"].value = [tuple(m.get(key, default)) for m in padded]
        self.program["mat_shininess"].value = [float(m.get("shininess", 0.0)) for m in padded]

    def set_lights(self, lights):
        """Replaces the lights of the loaded scene (the no-light frame takes [])."""
        if len(lights) > MAX_LIGHTS:
            raise ValueError(f"the peer takes at most {MAX_LIGHTS} lights")
        rows = []
        for l in lights:
            kind = {"point": 0, "spot": 1, "sun": 2}[l["type"]]
            direction = _unit(l.get("direction", (0, 0, -1)))
            cutoff = float(l.get("spot_cutoff", 180.0))
            rows.append({
                "type": kind, "position": tuple(l.get("position", (0, 0, 0))),
                "axis": tuple(-direction if kind == 2 else direction),
                "ambient": tuple(l.get("ambient", (0, 0, 0))), "diffuse": tuple(l.get("diffuse", (1, 1, 1))),
                "specular": tuple(l.get("specular", (1, 1, 1))), "attenuation": tuple(l.get("attenuation", (1, 0, 0))),
                "cos_cutoff": float(np.cos(np.radians(cutoff))) if kind == 1 and cutoff < 180 else -2.0,
                "exponent": float(l.get("spot_exponent", 0.0)),
            })
        pad = {"type": 0, "position": (0, 0, 0), "axis": (0, 0, 1), "ambient": (0, 0, 0), "diffuse": (0, 0, 0),
               "specular": (0, 0, 0), "attenuation": (1, 0, 0), "cos_cutoff": -2.0, "exponent": 0.0}
        rows += [pad] * (MAX_LIGHTS - len(rows))
        self.program["light_count"].value = len(lights)
        for key in ("type", "position", "axis", "ambient", "diffuse", "specular", "attenuation", "cos_cutoff", "exponent"):
            name = {"cos_cutoff": "light_cos_cutoff", "exponent": "light_exponent"}.get(key, f"light_{key}")
            self.program[name].value = [r[key] for r in rows]

    def render(self) -> None:
        """One frame, finished (the time a frame costs the GPU pipe)."""
        self.fbo.use()
        self.ctx.enable(self.moderngl.DEPTH_TEST)
        self.fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.vao.render(self.moderngl.TRIANGLES)
        self.ctx.finish()

    def image(self) -> np.ndarray:
        """The last frame as float32 (H, W, 3), row 0 at the top."""
        width, height = self.size
        raw = np.frombuffer(self.fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(height, width, 4)
        return np.flipud(raw[..., :3]).copy()
