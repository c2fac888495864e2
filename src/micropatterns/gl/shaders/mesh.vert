// mesh.vert — a mesh's triangles (micropatterns.mesh.view.MeshView.vertex_data: one vertex
// per corner, so that each carries its triangle's plane normal), z-up world units.

uniform mat4 mp_mesh_clip;    // world -> clip: MeshView.uniforms (the camera of scene.glsl)

in vec3 mp_position;
in vec3 mp_normal;           // shading normal (interpolated)
in vec2 mp_uv;               // the mesh's uv (zero where it has none)
in vec3 mp_face_normal;      // the triangle's plane normal (not unit)

out vec3 mp_v_world;
out vec3 mp_v_normal;
out vec2 mp_v_uv;
flat out vec3 mp_v_face;

void main()
{
    mp_v_world = mp_position;
    mp_v_normal = mp_normal;
    mp_v_uv = mp_uv;
    mp_v_face = mp_face_normal;
    gl_Position = mp_mesh_clip * vec4(mp_position, 1.0);
}
