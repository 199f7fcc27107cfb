//! Runs the shading kernel's bake sampler (kernels/bake_sample.cl, `rt_bake_probe`) on given
//! points, so tests can hold it against its plain-Rust twins.

use super::lighting::BakeSet;
use crate::cl::buffer::DeviceBuffer;
use crate::cl::kernel::{checked_kernel, KernelSig, Launch};
use crate::cl::Runtime;
use crate::error::Result;

const PROBE: KernelSig = KernelSig {
    name: "rt_bake_probe",
    args: &[
        ("bakes", "RtBake*"),
        ("model", "uint"),
        ("payload", "float*"),
        ("ctable", "uint*"),
        ("cvals", "uint*"),
        ("q", "float4*"),
        ("field", "uint"),
        ("out", "float*"),
    ],
};

/// The kernels of this file, for the registry's signature check (crate::kernels).
pub(crate) const SIGNATURES: &[&KernelSig] = &[&PROBE];

/// Field `field` ([slot][band]) of model `model`'s bake at lattice points `q`, as the kernel
/// samples it.
pub fn probe_bake(
    rt: &Runtime,
    set: &BakeSet,
    model: usize,
    field: usize,
    q: &[[f32; 3]],
) -> Result<Vec<f32>> {
    let kernel = checked_kernel(&rt.program, &PROBE)?;
    let queue = rt.queue()?;
    let ctx = &rt.context;
    let points: Vec<[f32; 4]> = q.iter().map(|p| [p[0], p[1], p[2], 0.0]).collect();
    let bakes = DeviceBuffer::from_slice(ctx, &queue, &set.table)?;
    let payload = DeviceBuffer::from_slice(ctx, &queue, &set.payload)?;
    let ctable = DeviceBuffer::from_slice(ctx, &queue, &set.ctable)?;
    let cvals = DeviceBuffer::from_slice(ctx, &queue, &set.cvalues)?;
    let qb = DeviceBuffer::from_slice(ctx, &queue, &points)?;
    let out = DeviceBuffer::<f32>::new(ctx, q.len().max(1))?;
    Launch::new(&kernel)
        .buf("bakes", &bakes)
        .scalar("model", &(model as u32))
        .buf("payload", &payload)
        .buf("ctable", &ctable)
        .buf("cvals", &cvals)
        .buf("q", &qb)
        .scalar("field", &(field as u32))
        .buf("out", &out)
        .run(&queue, &[q.len().max(1)])?;
    let mut v = out.read(&queue)?;
    v.truncate(q.len());
    Ok(v)
}
