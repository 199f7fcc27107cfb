//! A typed device buffer with the few blocking transfers the solvers need.

use std::ptr;

use opencl3::command_queue::CommandQueue;
use opencl3::context::Context;
use opencl3::memory::{Buffer, CL_MEM_READ_WRITE};
use opencl3::types::CL_BLOCKING;

use super::cl_err;
use crate::error::Result;

pub struct DeviceBuffer<T> {
    buf: Buffer<T>,
    len: usize,
}

impl<T: bytemuck::Pod> DeviceBuffer<T> {
    pub fn new(context: &Context, len: usize) -> Result<Self> {
        let mb = (len * std::mem::size_of::<T>()) as f64 / 1e6;
        let buf =
            unsafe { Buffer::<T>::create(context, CL_MEM_READ_WRITE, len.max(1), ptr::null_mut()) }
                .map_err(cl_err(format!("allocating a {mb:.1} MB device buffer")))?;
        Ok(DeviceBuffer { buf, len })
    }

    /// A buffer holding a copy of `data`.
    pub fn from_slice(context: &Context, queue: &CommandQueue, data: &[T]) -> Result<Self> {
        let mut b = Self::new(context, data.len())?;
        b.write(queue, data)?;
        Ok(b)
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    pub fn write(&mut self, queue: &CommandQueue, data: &[T]) -> Result<()> {
        assert_eq!(
            data.len(),
            self.len,
            "host slice and device buffer differ in length"
        );
        if data.is_empty() {
            return Ok(());
        }
        unsafe { queue.enqueue_write_buffer(&mut self.buf, CL_BLOCKING, 0, data, &[]) }
            .map_err(cl_err("writing a device buffer"))?;
        Ok(())
    }

    /// Reads the buffer's first `out.len()` elements into `out` (blocking).
    pub fn read_into(&self, queue: &CommandQueue, out: &mut [T]) -> Result<()> {
        assert!(out.len() <= self.len, "reading past a device buffer's end");
        if !out.is_empty() {
            unsafe { queue.enqueue_read_buffer(&self.buf, CL_BLOCKING, 0, out, &[]) }
                .map_err(cl_err("reading a device buffer"))?;
        }
        Ok(())
    }

    /// Reads `rows` rows of `row` elements, stored one after another from the buffer's start,
    /// into `out` from element `at` on, rows `pitch` elements apart (blocking): a tile read
    /// straight into its place in an image.
    pub fn read_rows_into(
        &self,
        queue: &CommandQueue,
        (row, rows): (usize, usize),
        out: &mut [T],
        at: usize,
        pitch: usize,
    ) -> Result<()> {
        assert!(row * rows <= self.len, "reading past a device buffer's end");
        assert!(row <= pitch, "rows overlap in the host slice");
        if row == 0 || rows == 0 {
            return Ok(());
        }
        assert!(
            at + (rows - 1) * pitch + row <= out.len(),
            "writing past a host slice's end"
        );
        let size = std::mem::size_of::<T>();
        let (buffer_origin, host_origin) = ([0usize; 3], [(at % pitch) * size, at / pitch, 0]);
        let region = [row * size, rows, 1];
        unsafe {
            queue.enqueue_read_buffer_rect(
                &self.buf,
                CL_BLOCKING,
                buffer_origin.as_ptr(),
                host_origin.as_ptr(),
                region.as_ptr(),
                row * size,
                0,
                pitch * size,
                0,
                out.as_mut_ptr().cast(),
                &[],
            )
        }
        .map_err(cl_err("reading device rows"))?;
        Ok(())
    }

    pub fn read(&self, queue: &CommandQueue) -> Result<Vec<T>> {
        let mut out = vec![T::zeroed(); self.len];
        if !out.is_empty() {
            unsafe { queue.enqueue_read_buffer(&self.buf, CL_BLOCKING, 0, &mut out, &[]) }
                .map_err(cl_err("reading a device buffer"))?;
        }
        Ok(out)
    }

    /// Writes compact host blocks into the device layout `b` describes; the rest of the
    /// buffer (padding, ghost nodes) becomes zero. One full write rather than rectangles:
    /// every byte the kernels may read is then initialised (Oclgrind checks this).
    pub fn write_blocks(&mut self, queue: &CommandQueue, data: &[T], b: &Blocks) -> Result<()> {
        self.write_blocks_staged(queue, data, b, &mut Vec::new())
    }

    /// [`DeviceBuffer::write_blocks`] through a host staging copy kept by the caller between
    /// writes of one layout: only the blocks are copied into it (its padding stays zero), so
    /// a frequent write does not allocate and clear a full-size buffer each time. Still one
    /// full write: Oclgrind takes rectangle writes as leaving memory uninitialised.
    pub fn write_blocks_staged(
        &mut self,
        queue: &CommandQueue,
        data: &[T],
        b: &Blocks,
        full: &mut Vec<T>,
    ) -> Result<()> {
        assert_eq!(data.len(), b.host_len());
        assert!(self.len >= b.device_len());
        if full.len() != self.len {
            *full = vec![T::zeroed(); self.len];
        }
        let (e, p, o) = (b.extent, b.pitch, b.origin);
        let field = p[0] * p[1] * p[2];
        for k in 0..b.fields {
            for z in 0..e[2] {
                for y in 0..e[1] {
                    let src = ((k * e[2] + z) * e[1] + y) * e[0];
                    let dst = k * field + ((o[2] + z) * p[1] + o[1] + y) * p[0] + o[0];
                    full[dst..dst + e[0]].copy_from_slice(&data[src..src + e[0]]);
                }
            }
        }
        self.write(queue, full)
    }

    /// Reads the device layout `b` describes back into compact host blocks.
    pub fn read_blocks(&self, queue: &CommandQueue, b: &Blocks) -> Result<Vec<T>> {
        assert!(self.len >= b.device_len());
        let mut out = vec![T::zeroed(); b.host_len()];
        let span = b.span();
        if span <= self.len && span * std::mem::size_of::<T>() <= GATHER_ON_HOST_BYTES {
            // One read and a gather here: a batch of small lattices is one block per member,
            // and each blocking rectangle read cost PoCL a wake-up of its threads (64 per
            // check of a batch of windows took most of the batch's time).
            let mut raw = vec![T::zeroed(); span];
            if !raw.is_empty() {
                unsafe { queue.enqueue_read_buffer(&self.buf, CL_BLOCKING, 0, &mut raw, &[]) }
                    .map_err(cl_err("reading lattice blocks"))?;
            }
            b.gather(&raw, &mut out);
            return Ok(out);
        }
        self.read_rects_into(queue, b, &mut out)?;
        Ok(out)
    }

    /// [`DeviceBuffer::read_blocks`] as one rectangle read per block, whatever the size (what
    /// it does for large layouts).
    pub fn read_blocks_rects(&self, queue: &CommandQueue, b: &Blocks) -> Result<Vec<T>> {
        assert!(self.len >= b.device_len());
        let mut out = vec![T::zeroed(); b.host_len()];
        self.read_rects_into(queue, b, &mut out)?;
        Ok(out)
    }

    fn read_rects_into(&self, queue: &CommandQueue, b: &Blocks, out: &mut [T]) -> Result<()> {
        for r in b.rects::<T>() {
            unsafe {
                queue.enqueue_read_buffer_rect(
                    &self.buf,
                    CL_BLOCKING,
                    r.device_origin.as_ptr(),
                    r.host_origin.as_ptr(),
                    r.region.as_ptr(),
                    r.device_pitch[0],
                    r.device_pitch[1],
                    r.host_pitch[0],
                    r.host_pitch[1],
                    out.as_mut_ptr() as *mut std::ffi::c_void,
                    &[],
                )
            }
            .map_err(cl_err("reading a lattice block"))?;
        }
        Ok(())
    }

    /// Sets the whole buffer to `value`, as one blocking write from the host rather than
    /// `clEnqueueFillBuffer`: Oclgrind 21.10 reports memory set by a fill as uninitialised when a
    /// kernel later reads it (even after a full write over it), which would hide real reports.
    /// Used for small per-frame buffers and one-off zeroing, so the host copy costs little.
    pub fn fill(&mut self, queue: &CommandQueue, value: T) -> Result<()> {
        if self.len == 0 {
            return Ok(());
        }
        self.write(queue, &vec![value; self.len])
    }

    pub fn raw(&self) -> &Buffer<T> {
        &self.buf
    }
}

/// Reads of lattice blocks up to this size copy the whole device layout once and gather the
/// blocks on the host; larger ones (a big lattice's state) read rectangles, so the host never
/// holds the ghost padding of gigabytes.
const GATHER_ON_HOST_BYTES: usize = 256 << 20;

/// `fields` stacked 3D blocks of `extent` (x fastest), compact on the host, and on the device
/// blocks of `pitch` with the data at `origin` inside each: the lattice's ghost padding is added
/// or dropped by the copy itself.
pub struct Blocks {
    pub fields: usize,
    pub extent: [usize; 3],
    pub pitch: [usize; 3],
    pub origin: [usize; 3],
}

/// One rectangular copy, in bytes along x and in rows and slices otherwise (clEnqueue*Rect).
struct Rect {
    device_origin: [usize; 3],
    host_origin: [usize; 3],
    region: [usize; 3],
    device_pitch: [usize; 2],
    host_pitch: [usize; 2],
}

impl Blocks {
    fn host_len(&self) -> usize {
        self.fields * self.extent.iter().product::<usize>()
    }

    fn device_len(&self) -> usize {
        self.fields * self.pitch.iter().product::<usize>()
    }

    /// Where row (y, z) of field k starts on the device, in elements (what [`Blocks::rects`]
    /// address).
    fn row(&self, k: usize, y: usize, z: usize) -> usize {
        let (p, o) = (self.pitch, self.origin);
        o[0] + p[0] * ((o[1] + y) + p[1] * (o[2] + z + k * p[2]))
    }

    /// Elements from the device buffer's start to the end of the last block's last row.
    fn span(&self) -> usize {
        let e = self.extent;
        if self.fields == 0 || e.contains(&0) {
            return 0;
        }
        self.row(self.fields - 1, e[1] - 1, e[2] - 1) + e[0]
    }

    /// The compact blocks of `device` (the device buffer from its start) into `host`.
    fn gather<T: Copy>(&self, device: &[T], host: &mut [T]) {
        let e = self.extent;
        let mut at = 0;
        for k in 0..self.fields {
            for z in 0..e[2] {
                for y in 0..e[1] {
                    let from = self.row(k, y, z);
                    host[at..at + e[0]].copy_from_slice(&device[from..from + e[0]]);
                    at += e[0];
                }
            }
        }
    }

    fn rects<T>(&self) -> impl Iterator<Item = Rect> + '_ {
        let sz = std::mem::size_of::<T>();
        let (e, p, o) = (self.extent, self.pitch, self.origin);
        (0..self.fields).map(move |k| Rect {
            device_origin: [o[0] * sz, o[1], o[2] + k * p[2]],
            host_origin: [0, 0, k * e[2]],
            region: [e[0] * sz, e[1], e[2]],
            device_pitch: [p[0] * sz, p[0] * p[1] * sz],
            host_pitch: [e[0] * sz, e[0] * e[1] * sz],
        })
    }
}
