//! WGSL types and host-shareable struct layout computed in Rust (thesis 5.5.3).
//!
//! Layout follows the WGSL storage-buffer rules (alignment and size per type); fields are
//! reordered by decreasing alignment so the struct needs as little padding as possible.

use std::fmt;

/// A host-shareable WGSL type.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum WgslType {
    /// `f32`
    F32,
    /// `u32`
    U32,
    /// `i32`
    I32,
    /// `vecN<f32>` with N in 2..=4.
    VecF32(u32),
    /// `vecN<u32>` with N in 2..=4.
    VecU32(u32),
    /// `vecN<i32>` with N in 2..=4.
    VecI32(u32),
    /// Fixed-size `array<T, N>`.
    Array(Box<WgslType>, u32),
    /// A named struct.
    Struct(StructDef),
}

impl WgslType {
    /// Alignment in bytes (WGSL `AlignOf`).
    pub fn align(&self) -> u32 {
        match self {
            WgslType::F32 | WgslType::U32 | WgslType::I32 => 4,
            WgslType::VecF32(n) | WgslType::VecU32(n) | WgslType::VecI32(n) => {
                if *n == 2 {
                    8
                } else {
                    16
                }
            }
            WgslType::Array(t, _) => t.align(),
            WgslType::Struct(s) => s.layout().align,
        }
    }

    /// Size in bytes (WGSL `SizeOf`).
    pub fn size(&self) -> u32 {
        match self {
            WgslType::F32 | WgslType::U32 | WgslType::I32 => 4,
            WgslType::VecF32(n) | WgslType::VecU32(n) | WgslType::VecI32(n) => 4 * n,
            WgslType::Array(t, n) => stride_of(t) * n,
            WgslType::Struct(s) => s.layout().size,
        }
    }
}

/// Array element stride: the element size rounded up to its alignment.
pub fn stride_of(t: &WgslType) -> u32 {
    round_up(t.size(), t.align())
}

fn round_up(x: u32, align: u32) -> u32 {
    x.div_ceil(align) * align
}

impl fmt::Display for WgslType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WgslType::F32 => write!(f, "f32"),
            WgslType::U32 => write!(f, "u32"),
            WgslType::I32 => write!(f, "i32"),
            WgslType::VecF32(n) => write!(f, "vec{n}<f32>"),
            WgslType::VecU32(n) => write!(f, "vec{n}<u32>"),
            WgslType::VecI32(n) => write!(f, "vec{n}<i32>"),
            WgslType::Array(t, n) => write!(f, "array<{t}, {n}>"),
            WgslType::Struct(s) => write!(f, "{}", s.name),
        }
    }
}

/// A struct definition assembled in parts (framework fields plus user fields).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StructDef {
    /// WGSL name of the struct.
    pub name: String,
    /// Fields in declaration order (the layout may reorder them).
    pub fields: Vec<(String, WgslType)>,
}

/// The computed layout of a [`StructDef`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StructLayout {
    /// Fields in layout order with their byte offsets.
    pub fields: Vec<(String, WgslType, u32)>,
    /// Size in bytes, a multiple of `align`.
    pub size: u32,
    /// Alignment in bytes.
    pub align: u32,
}

impl StructDef {
    /// A struct named `name` with no fields yet.
    pub fn new(name: impl Into<String>) -> Self {
        Self { name: name.into(), fields: Vec::new() }
    }

    /// Adds a field.
    pub fn field(mut self, name: impl Into<String>, ty: WgslType) -> Self {
        self.fields.push((name.into(), ty));
        self
    }

    /// Layout with fields sorted by decreasing alignment (stable), which minimises padding.
    pub fn layout(&self) -> StructLayout {
        let mut order: Vec<&(String, WgslType)> = self.fields.iter().collect();
        order.sort_by_key(|(_, t)| std::cmp::Reverse(t.align()));
        let mut offset = 0;
        let mut align = 4;
        let mut fields = Vec::new();
        for (name, ty) in order {
            offset = round_up(offset, ty.align());
            fields.push((name.clone(), ty.clone(), offset));
            offset += ty.size();
            align = align.max(ty.align());
        }
        StructLayout { fields, size: round_up(offset.max(4), align), align }
    }

    /// WGSL declaration, fields in layout order.
    pub fn wgsl(&self) -> String {
        let mut out = format!("struct {} {{\n", self.name);
        for (name, ty, _) in self.layout().fields {
            out.push_str(&format!("    {name}: {ty},\n"));
        }
        out.push_str("}\n");
        out
    }
}

impl StructLayout {
    /// Byte offset of field `name`.
    pub fn offset(&self, name: &str) -> Option<u32> {
        self.fields.iter().find(|(n, _, _)| n == name).map(|(_, _, o)| *o)
    }
}

/// Writes values into the bytes of one struct instance following a [`StructLayout`].
#[derive(Debug, Clone)]
pub struct StructWriter<'a> {
    layout: &'a StructLayout,
    bytes: Vec<u8>,
}

impl<'a> StructWriter<'a> {
    /// A zeroed instance.
    pub fn new(layout: &'a StructLayout) -> Self {
        Self { layout, bytes: vec![0; layout.size as usize] }
    }

    fn put(&mut self, name: &str, words: impl IntoIterator<Item = u32>) -> &mut Self {
        let (_, ty, offset) = self
            .layout
            .fields
            .iter()
            .find(|(n, _, _)| n == name)
            .unwrap_or_else(|| panic!("struct has no field `{name}`"));
        let stride = match ty {
            WgslType::Array(t, _) => stride_of(t),
            _ => 4,
        };
        let capacity = (ty.size() / stride) as usize;
        for (i, w) in words.into_iter().take(capacity).enumerate() {
            let at = (*offset + i as u32 * stride) as usize;
            self.bytes[at..at + 4].copy_from_slice(&w.to_le_bytes());
        }
        self
    }

    /// Sets a `u32` field or the elements of a `u32` array field.
    pub fn u32s(&mut self, name: &str, values: &[u32]) -> &mut Self {
        self.put(name, values.iter().copied())
    }

    /// Sets an `i32` field or the elements of an `i32` array field.
    pub fn i32s(&mut self, name: &str, values: &[i32]) -> &mut Self {
        self.put(name, values.iter().map(|&v| v as u32))
    }

    /// Sets an `f32` field or the elements of an `f32` array field.
    pub fn f32s(&mut self, name: &str, values: &[f32]) -> &mut Self {
        self.put(name, values.iter().map(|v| v.to_bits()))
    }

    /// The finished bytes.
    pub fn finish(self) -> Vec<u8> {
        self.bytes
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reordering_removes_padding() {
        let s = StructDef::new("S")
            .field("a", WgslType::F32)
            .field("b", WgslType::VecF32(3))
            .field("c", WgslType::F32)
            .field("d", WgslType::VecF32(2));
        let l = s.layout();
        assert_eq!(l.offset("b"), Some(0));
        assert_eq!(l.offset("d"), Some(16));
        assert_eq!(l.size, 32);
        assert_eq!(l.align, 16);
    }

    #[test]
    fn arrays_use_element_stride() {
        let t = WgslType::Array(Box::new(WgslType::VecF32(3)), 4);
        assert_eq!(t.size(), 64);
        assert_eq!(WgslType::Array(Box::new(WgslType::F32), 5).size(), 20);
    }

    #[test]
    fn writer_places_words_at_offsets() {
        let s = StructDef::new("S")
            .field("x", WgslType::U32)
            .field("v", WgslType::Array(Box::new(WgslType::F32), 2));
        let l = s.layout();
        let mut w = StructWriter::new(&l);
        w.u32s("x", &[7]).f32s("v", &[1.0, 2.0]);
        let b = w.finish();
        assert_eq!(u32::from_le_bytes(b[0..4].try_into().unwrap()), 7);
        assert_eq!(f32::from_le_bytes(b[8..12].try_into().unwrap()), 2.0);
    }
}
