//! The process's one OpenCL program: every layer registers what its kernels share with the
//! host (structs, constants, generated code) and its sources, in build order; `cl` builds it
//! and checks the layouts when a command creates its runtime.

use std::sync::Arc;

use crate::cl::kernel::KernelSig;
use crate::cl::program::ProgramSpec;
use crate::cl::runtime::DEVICE_ENV;
use crate::cl::Runtime;
use crate::error::Result;

/// Lattice update, ray tracing, compressed-bake constants, shading, reference path tracing:
/// later layers use what earlier ones define.
pub fn program() -> ProgramSpec {
    ProgramSpec {
        parts: vec![
            crate::solve::layout::kernel_parts(),
            crate::accel::layout::kernel_parts(),
            crate::compress::kernel_parts(),
            crate::render::layout::kernel_parts(),
            crate::pathtrace::layout::kernel_parts(),
        ],
    }
}

/// The device `FORESTCL_DEVICE` names (else the first that builds the program), its context
/// and the built program: what a command creates once and hands to every layer that launches
/// kernels.
pub fn runtime() -> Result<Arc<Runtime>> {
    let selector = std::env::var(DEVICE_ENV).ok();
    Runtime::create(selector.as_deref(), &program()).map(Arc::new)
}

/// Every kernel's host-side signature (name, argument names and types, in order), as the
/// layers declare them. tests/kernel_signatures.rs holds each against the kernel's own
/// declaration in the preprocessed source, with no device; `checked_kernel` checks them again
/// against the device compiler.
pub fn signatures() -> Vec<&'static KernelSig> {
    [
        crate::cl::program::SIGNATURES,
        crate::solve::opencl::SIGNATURES,
        crate::solve::inplace::SIGNATURES,
        crate::solve::sweep::signatures::SIGNATURES,
        crate::render::tracer::SIGNATURES,
        crate::render::primary::SIGNATURES,
        crate::render::frame::SIGNATURES,
        crate::render::pixels::SIGNATURES,
        crate::render::probe::SIGNATURES,
        crate::pathtrace::SIGNATURES,
    ]
    .concat()
}

/// The program's whole source, prelude included (for tests and inspection).
pub fn full_source() -> String {
    program().source()
}

#[cfg(test)]
mod tests {
    #[test]
    fn every_shared_struct_is_generated_with_an_assert_per_field() {
        let spec = super::program();
        spec.check().unwrap();
        let src = spec.source();
        let structs = spec.structs();
        for name in [
            "LbParams",
            "RtNode",
            "RtTri",
            "RtTriAttr",
            "RtMaterial",
            "RtInstance",
            "RtScene",
            "RtFrame",
            "RtCamera",
            "RtCoarse",
            "RtLight",
            "RtBake",
        ] {
            let l = structs.iter().find(|l| l.name == name).unwrap();
            assert!(src.contains(&format!("}} {name};")), "no typedef of {name}");
            for f in &l.fields {
                let a = format!("__builtin_offsetof({name}, {}) == {}", f.name(), f.offset);
                assert!(src.contains(&a), "no assert {a}");
            }
        }
        // Every field of the structs the issue named is described, so none can be swapped
        // unseen.
        let fields = |n: &str| {
            let l = structs.iter().find(|l| l.name == n).unwrap();
            l.fields.iter().map(|f| f.name()).collect::<Vec<_>>()
        };
        assert_eq!(fields("RtLight"), ["slot", "w"]);
        assert!(fields("RtBake").ends_with(&["entries", "values", "moments", "ground"]));
        assert!(fields("RtFrame").ends_with(&["gw", "gmap", "gmap_dims"]));
        assert!(src.contains("#define LB_Q 19"));
        assert!(src.contains("LB_CX[LB_Q] = {0, 1, -1, 0, 0, 0, 0, 1, 1, -1, -1"));
        assert!(src.contains("#define RT_MISS 0xFFFFFFFFu"));
        assert!(src.contains("#define RT_NOT_STORED 0xFFFFFFFFu"));
        // The ray and hit buffers' strides and field order come from accel::layout's SoA
        // descriptions, on both sides.
        use crate::accel::layout::{HITS_F, HITS_U, RAYS};
        assert_eq!((RAYS.stride(), HITS_F.stride(), HITS_U.stride()), (7, 3, 2));
        for (d, v) in [
            ("RT_RAY_WORDS", 7),
            ("RT_RAY_TMAX", 6),
            ("RT_HIT_F_WORDS", 3),
            ("RT_HIT_V", 2),
            ("RT_HIT_U_WORDS", 2),
            ("RT_HIT_PRIM", 1),
        ] {
            assert!(
                src.contains(&format!("#define {d} {v}\n")),
                "no #define {d} {v}"
            );
        }
        assert!(src.contains("r[RT_RAY_TMAX * n + i] = tmax;"));
    }
}
