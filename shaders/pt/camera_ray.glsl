// The camera ray of the path tracers' ray-generation shaders: through `pixel` (in
// pixels, from the top left) from the near plane, by the frame's inverse matrices (any
// projection the camera module makes). Include after frame.glsl and brdf.glsl.
#ifndef HIMALAYA_CAMERA_RAY_GLSL
#define HIMALAYA_CAMERA_RAY_GLSL

vec3 camera_ray(vec2 pixel, out vec3 origin) {
    vec2 ndc = pixel / vec2(g_frame.viewport) * 2.0 - 1.0;
    vec4 near_point = g_frame.inv_proj * vec4(ndc, 1.0, 1.0);
    vec4 far_point = g_frame.inv_proj * vec4(ndc, 1e-6, 1.0);
    vec3 a = (g_frame.inv_view * vec4(near_point.xyz / near_point.w, 1.0)).xyz;
    vec3 b = (g_frame.inv_view * vec4(far_point.xyz / far_point.w, 1.0)).xyz;
    origin = a;
    return safe_normalize(b - a, vec3(0.0, 0.0, -1.0));
}

#endif
