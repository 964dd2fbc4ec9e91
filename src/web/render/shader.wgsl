// Part surfaces (flat-shaded facets from screen-space derivatives, headlight) and overlay lines.
// WebGL2-safe: uniforms only, no storage buffers, no per-vertex normals.

struct Globals {
    clip_from_world: mat4x4<f32>,
    // xyz: eye position (mm).
    eye: vec4<f32>,
    // x: 1 when the heat map replaces part colours; y: ambient light fraction; z: 1 when the target is
    // linear and the shader writes sRGB-encoded values.
    params: vec4<f32>,
};

struct Draw {
    // Linear rgb of the part, a: opacity.
    color: vec4<f32>,
};

@group(0) @binding(0) var<uniform> globals: Globals;
@group(0) @binding(1) var<uniform> draw: Draw;

struct SurfaceOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) heat: f32,
};

@vertex
fn vs_surface(@location(0) position: vec3<f32>, @location(1) heat: f32) -> SurfaceOut {
    var out: SurfaceOut;
    out.clip = globals.clip_from_world * vec4<f32>(position, 1.0);
    out.world = position;
    out.heat = heat;
    return out;
}

fn srgb_to_linear(c: vec3<f32>) -> vec3<f32> {
    let lo = c / 12.92;
    let hi = pow((c + vec3<f32>(0.055)) / 1.055, vec3<f32>(2.4));
    return select(hi, lo, c <= vec3<f32>(0.04045));
}

fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let x = clamp(c, vec3<f32>(0.0), vec3<f32>(1.0));
    let lo = x * 12.92;
    let hi = 1.055 * pow(x, vec3<f32>(1.0 / 2.4)) - vec3<f32>(0.055);
    return select(hi, lo, x <= vec3<f32>(0.0031308));
}

// What the target stores for a linear colour.
fn output(linear: vec4<f32>) -> vec4<f32> {
    if globals.params.z > 0.5 {
        return vec4<f32>(linear_to_srgb(linear.rgb), linear.a);
    }
    return linear;
}

// 0 good (blue) -> green -> yellow -> 1 worst (red), in sRGB.
fn heat_ramp(t: f32) -> vec3<f32> {
    let x = clamp(t, 0.0, 1.0) * 3.0;
    let blue = vec3<f32>(0.15, 0.30, 0.95);
    let green = vec3<f32>(0.15, 0.80, 0.30);
    let yellow = vec3<f32>(0.98, 0.88, 0.15);
    let red = vec3<f32>(0.90, 0.12, 0.10);
    if x < 1.0 {
        return mix(blue, green, x);
    }
    if x < 2.0 {
        return mix(green, yellow, x - 1.0);
    }
    return mix(yellow, red, x - 2.0);
}

@fragment
fn fs_surface(in: SurfaceOut) -> @location(0) vec4<f32> {
    // Derivatives first, in uniform control flow.
    let facet = cross(dpdx(in.world), dpdy(in.world));
    let to_eye = normalize(globals.eye.xyz - in.world);
    let len = length(facet);
    var n = to_eye;
    if len > 1e-12 {
        n = facet / len;
    }
    // Two-sided: the facet faces the viewer.
    if dot(n, to_eye) < 0.0 {
        n = -n;
    }
    var base = draw.color.rgb;
    if globals.params.x > 0.5 {
        if in.heat < 0.0 {
            base = srgb_to_linear(vec3<f32>(0.45, 0.45, 0.47));
        } else {
            base = srgb_to_linear(heat_ramp(in.heat));
        }
    }
    let ambient = globals.params.y;
    let diffuse = max(dot(n, to_eye), 0.0);
    let specular = 0.08 * pow(diffuse, 40.0);
    let rgb = base * (ambient + (1.0 - ambient) * diffuse) + vec3<f32>(specular);
    return output(vec4<f32>(rgb, draw.color.a));
}

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_line(@location(0) position: vec3<f32>, @location(1) color: vec4<f32>) -> LineOut {
    var out: LineOut;
    out.clip = globals.clip_from_world * vec4<f32>(position, 1.0);
    out.color = color;
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    return output(in.color);
}
