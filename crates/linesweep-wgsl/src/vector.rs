//! N-D vector types and helpers for the kernel's dimension (thesis alg. 10–11).
//!
//! For n in 2..=4 `Vec` is `vecN<f32>` and the helpers wrap WGSL built-ins; for n = 1 it is
//! `f32`; above 4 it is `array<f32, n>` and the helpers are generated unrolled. Only the
//! helpers a kernel calls are emitted.

/// Names of the helpers this module can generate.
pub const HELPERS: [&str; 11] = [
    "vec_get",
    "vec_add",
    "vec_sub",
    "vec_mul",
    "vec_div",
    "vec_scale",
    "vec_dot",
    "vec_length",
    "vec_normalize",
    "vec_round",
    "vec_from_ivec",
];

/// `Vec` and `IVec` for dimension `dim`.
pub fn vector_types(dim: usize) -> (String, String) {
    match dim {
        1 => ("f32".into(), "i32".into()),
        2..=4 => (format!("vec{dim}<f32>"), format!("vec{dim}<i32>")),
        _ => (format!("array<f32, {dim}>"), format!("array<i32, {dim}>")),
    }
}

/// `fn to_vec(a: array<f32, DIM>) -> Vec`, converting the prelude's arrays.
pub fn to_vec(dim: usize) -> String {
    let body = match dim {
        1 => "a[0]".to_string(),
        2..=4 => format!("Vec({})", (0..dim).map(|i| format!("a[{i}]")).collect::<Vec<_>>().join(", ")),
        _ => "a".to_string(),
    };
    format!("fn to_vec(a: array<f32, DIM>) -> Vec {{\n    return {body};\n}}\n")
}

fn unrolled(dim: usize, f: impl Fn(usize) -> String) -> String {
    (0..dim).map(f).collect::<Vec<_>>().join(", ")
}

/// The definition of helper `name` for dimension `dim`.
pub fn helper(name: &str, dim: usize) -> Option<String> {
    let native = dim <= 4;
    let elementwise = |op: &str| {
        if native {
            format!("return a {op} b;")
        } else {
            format!("return Vec({});", unrolled(dim, |i| format!("a[{i}] {op} b[{i}]")))
        }
    };
    let body = match name {
        "vec_get" => (
            "a: Vec, i: u32",
            "f32",
            if dim == 1 { "return a;".into() } else { "var c = a;\n    return c[i];".into() },
        ),
        "vec_add" => ("a: Vec, b: Vec", "Vec", elementwise("+")),
        "vec_sub" => ("a: Vec, b: Vec", "Vec", elementwise("-")),
        "vec_mul" => ("a: Vec, b: Vec", "Vec", elementwise("*")),
        "vec_div" => ("a: Vec, b: Vec", "Vec", elementwise("/")),
        "vec_scale" => (
            "a: Vec, s: f32",
            "Vec",
            if native {
                "return a * s;".into()
            } else {
                format!("return Vec({});", unrolled(dim, |i| format!("a[{i}] * s")))
            },
        ),
        "vec_dot" => (
            "a: Vec, b: Vec",
            "f32",
            match dim {
                1 => "return a * b;".into(),
                2..=4 => "return dot(a, b);".into(),
                _ => format!(
                    "return {};",
                    (0..dim).map(|i| format!("a[{i}] * b[{i}]")).collect::<Vec<_>>().join(" + ")
                ),
            },
        ),
        "vec_length" => ("a: Vec", "f32", "return sqrt(vec_dot(a, a));".into()),
        "vec_normalize" => ("a: Vec", "Vec", "return vec_scale(a, 1.0 / vec_length(a));".into()),
        "vec_round" => (
            "a: Vec",
            "IVec",
            if native {
                "return IVec(floor(a + 0.5));".into()
            } else {
                format!("return IVec({});", unrolled(dim, |i| format!("i32(floor(a[{i}] + 0.5))")))
            },
        ),
        "vec_from_ivec" => (
            "a: IVec",
            "Vec",
            if native {
                "return Vec(a);".into()
            } else {
                format!("return Vec({});", unrolled(dim, |i| format!("f32(a[{i}])")))
            },
        ),
        _ => return None,
    };
    let (params, ret, body) = body;
    Some(format!("fn {name}({params}) -> {ret} {{\n    {body}\n}}\n"))
}

/// Definitions of the helpers called in `source` (and those they call), in dependency order.
pub fn helpers_used(source: &str, dim: usize) -> String {
    let mut wanted: Vec<&str> =
        HELPERS.iter().copied().filter(|h| source.contains(&format!("{h}("))).collect();
    if wanted.contains(&"vec_normalize") {
        wanted.extend(["vec_scale", "vec_length"]);
    }
    if wanted.contains(&"vec_length") {
        wanted.push("vec_dot");
    }
    HELPERS.iter().filter(|h| wanted.contains(h)).filter_map(|h| helper(h, dim)).collect()
}
