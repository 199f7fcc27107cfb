//! Structs that cross the host/kernel boundary, described once in Rust. Each is `#[repr(C)]`,
//! Pod and free of `float3` (16 bytes in OpenCL C); [`kernel_struct!`] lists its fields with
//! their OpenCL C declarations, and from that one description come the C typedef in the
//! generated prelude, a `_Static_assert` on the size and on every field's offset, and the
//! start-up probe kernel that reports the layout the device compiler actually chose.

use std::fmt::Write;

/// One field as the kernels see it.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    /// The OpenCL C declaration, e.g. `float4 w2l[3]`.
    pub decl: &'static str,
    /// The Rust field it describes (`w2l`, or a path into a nested struct).
    pub rust: &'static str,
    /// Offset and size in the Rust type.
    pub offset: usize,
    pub size: usize,
}

impl Field {
    /// The declared name (`w2l` of `float4 w2l[3]`).
    pub fn name(&self) -> &'static str {
        let last = self.decl.split_whitespace().last().unwrap_or("");
        last.split('[').next().unwrap_or(last)
    }

    /// Bytes the C declaration takes, from its type and array length (None: unknown type).
    pub fn c_size(&self) -> Option<usize> {
        let mut words = self.decl.split_whitespace();
        let ty = words.next()?;
        let count = match self.decl.split_once('[') {
            Some((_, rest)) => rest.trim_end_matches(']').trim().parse().ok()?,
            None => 1,
        };
        let scalar = |base: &str| match base {
            "char" | "uchar" => Some(1),
            "short" | "ushort" | "half" => Some(2),
            "int" | "uint" | "float" => Some(4),
            "long" | "ulong" | "double" => Some(8),
            _ => None,
        };
        let lanes_at = ty.find(|c: char| c.is_ascii_digit()).unwrap_or(ty.len());
        let lanes: usize = ty[lanes_at..].parse().unwrap_or(1);
        Some(scalar(&ty[..lanes_at])? * lanes * count)
    }
}

/// A struct as the kernels see it.
#[derive(Clone, Debug, PartialEq)]
pub struct StructLayout {
    /// The OpenCL C type name (the typedef).
    pub name: &'static str,
    /// Where the Rust type is defined, for messages.
    pub rust: &'static str,
    pub size: usize,
    /// In declaration order as written; the typedef orders them by offset.
    pub fields: Vec<Field>,
}

/// A Rust type with a kernel-side twin.
pub trait KernelStruct: bytemuck::Pod {
    fn layout() -> StructLayout;
}

/// Size of the field a projection closure picks (type inference does the work).
pub fn field_size<T, F>(_pick: impl Fn(&T) -> &F) -> usize {
    std::mem::size_of::<F>()
}

/// `kernel_struct!(RustType as "CName" { "float4 min" => aabb.min, "uint count" => count })`
/// implements [`KernelStruct`]: each OpenCL C declaration is tied to the Rust field (a path,
/// for nested fields) whose offset and size it must have. Bytes no declaration covers become
/// padding in the typedef.
#[macro_export]
macro_rules! kernel_struct {
    ($ty:ty as $cname:literal { $($decl:literal => $($path:ident).+),+ $(,)? }) => {
        impl $crate::cl::layout::KernelStruct for $ty {
            fn layout() -> $crate::cl::layout::StructLayout {
                $crate::cl::layout::StructLayout {
                    name: $cname,
                    rust: concat!(module_path!(), "::", stringify!($ty)),
                    size: ::std::mem::size_of::<$ty>(),
                    fields: vec![$($crate::cl::layout::Field {
                        decl: $decl,
                        rust: stringify!($($path).+),
                        offset: ::std::mem::offset_of!($ty, $($path).+),
                        size: $crate::cl::layout::field_size(|s: &$ty| &s.$($path).+),
                    }),+],
                }
            }
        }
    };
}

impl StructLayout {
    /// Checks the description against the Rust type: every declaration's C size equals its
    /// field's, fields do not overlap and stay inside the struct.
    pub fn check(&self) -> Result<(), String> {
        let mut end = 0;
        for f in self.sorted() {
            let c = f
                .c_size()
                .ok_or_else(|| format!("{}: unknown OpenCL C type in `{}`", self.rust, f.decl))?;
            let rust = f.rust.rsplit('.').next().unwrap_or(f.rust).trim();
            if f.name() != rust {
                return Err(format!(
                    "{}: the kernel's field `{}` is `{rust}` on the host; the names must agree",
                    self.rust,
                    f.name()
                ));
            }
            if c != f.size {
                return Err(format!(
                    "{}: `{}` takes {c} bytes in OpenCL C, the Rust field {}",
                    self.rust, f.decl, f.size
                ));
            }
            if f.offset < end || f.offset + f.size > self.size {
                return Err(format!(
                    "{}: `{}` overlaps another field",
                    self.rust, f.decl
                ));
            }
            end = f.offset + f.size;
        }
        Ok(())
    }

    fn sorted(&self) -> Vec<&Field> {
        let mut v: Vec<&Field> = self.fields.iter().collect();
        v.sort_by_key(|f| f.offset);
        v
    }

    /// The typedef (fields in offset order, gaps as `uchar` padding) and its asserts.
    pub fn c_source(&self) -> String {
        let mut s = format!(
            "/* {}, from {} */\ntypedef struct {{\n",
            self.name, self.rust
        );
        let mut end = 0;
        for f in self.sorted() {
            if f.offset > end {
                writeln!(s, "    uchar _pad{end}[{}];", f.offset - end).unwrap();
            }
            writeln!(s, "    {};", f.decl).unwrap();
            end = f.offset + f.size;
        }
        if self.size > end {
            writeln!(s, "    uchar _pad{end}[{}];", self.size - end).unwrap();
        }
        writeln!(s, "}} {};", self.name).unwrap();
        let n = self.name;
        writeln!(
            s,
            "_Static_assert(sizeof({n}) == {}, \"{n} size differs from the host ({})\");",
            self.size, self.rust
        )
        .unwrap();
        for f in &self.fields {
            writeln!(
                s,
                "_Static_assert(__builtin_offsetof({n}, {}) == {}, \"{n}.{} offset differs from the host\");",
                f.name(),
                f.offset,
                f.name()
            )
            .unwrap();
        }
        s
    }

    /// Size, then every field's offset: what the probe reports for this struct.
    pub fn probe_values(&self) -> Vec<u32> {
        std::iter::once(self.size as u32)
            .chain(self.fields.iter().map(|f| f.offset as u32))
            .collect()
    }
}

/// The probe kernel `layout_probe(global uint *out)`: per struct, in order, its size and the
/// offset of each described field, as the device compiler laid them out.
pub fn probe_source(structs: &[StructLayout]) -> String {
    let mut s = String::from("kernel void layout_probe(global uint *out) {\n    uint k = 0;\n");
    for l in structs {
        writeln!(s, "    out[k++] = sizeof({});", l.name).unwrap();
        for f in &l.fields {
            writeln!(
                s,
                "    out[k++] = __builtin_offsetof({}, {});",
                l.name,
                f.name()
            )
            .unwrap();
        }
    }
    s.push_str("}\n");
    s
}

/// What the probe must report for `structs`.
pub fn expected_probe(structs: &[StructLayout]) -> Vec<u32> {
    structs.iter().flat_map(|l| l.probe_values()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use bytemuck::{Pod, Zeroable};

    #[repr(C)]
    #[derive(Clone, Copy, Pod, Zeroable)]
    struct Demo {
        a: [f32; 4],
        n: u32,
        _pad: [u32; 3],
        rows: [[f32; 4]; 2],
    }
    kernel_struct!(Demo as "Demo" { "float4 rows[2]" => rows, "float4 a" => a, "uint n" => n });

    #[test]
    fn typedef_orders_fields_pads_gaps_and_asserts_every_offset() {
        let l = Demo::layout();
        assert_eq!(l.check(), Ok(()));
        let c = l.c_source();
        let a = c.find("float4 a;").unwrap();
        let n = c.find("uint n;").unwrap();
        let pad = c.find("uchar _pad20[12];").unwrap();
        let rows = c.find("float4 rows[2];").unwrap();
        assert!(a < n && n < pad && pad < rows, "{c}");
        for f in ["rows) == 32", "a) == 0", "n) == 16", "sizeof(Demo) == 64"] {
            assert!(c.contains(f), "missing {f} in {c}");
        }
        assert_eq!(l.probe_values(), vec![64, 32, 0, 16]);
    }

    #[test]
    fn a_declaration_of_the_wrong_size_is_refused() {
        let mut l = Demo::layout();
        l.fields[2].decl = "ulong n";
        assert!(l.check().unwrap_err().contains("8 bytes"));
        l.fields[2].decl = "mystery n";
        assert!(l.check().unwrap_err().contains("unknown"));
    }

    #[test]
    fn a_kernel_field_named_otherwise_than_its_rust_field_is_refused() {
        let mut l = Demo::layout();
        l.fields[2].decl = "uint count";
        let e = l.check().unwrap_err();
        assert!(e.contains("`count` is `n` on the host"), "{e}");
    }
}
