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

    pub fn read(&self, queue: &CommandQueue) -> Result<Vec<T>> {
        let mut out = vec![T::zeroed(); self.len];
        self.read_into(queue, &mut out)?;
        Ok(out)
    }

    pub fn read_into(&self, queue: &CommandQueue, out: &mut [T]) -> Result<()> {
        assert_eq!(out.len(), self.len);
        if out.is_empty() {
            return Ok(());
        }
        unsafe { queue.enqueue_read_buffer(&self.buf, CL_BLOCKING, 0, out, &[]) }
            .map_err(cl_err("reading a device buffer"))?;
        Ok(())
    }

    /// Copies `fields` stacked blocks of `extent` (x fastest) between compact host memory and
    /// blocks of `pitch` on the device, at `origin` inside each device block: the lattice's
    /// ghost padding is added or dropped by the copy itself.
    pub fn write_blocks(
        &mut self,
        queue: &CommandQueue,
        data: &[T],
        fields: usize,
        extent: [usize; 3],
        pitch: [usize; 3],
        origin: [usize; 3],
    ) -> Result<()> {
        let sz = std::mem::size_of::<T>();
        let host_block: usize = extent.iter().product();
        let dev_block: usize = pitch.iter().product();
        assert_eq!(data.len(), fields * host_block);
        assert!(self.len >= fields * dev_block);
        for k in 0..fields {
            let dev_origin = [origin[0] * sz, origin[1], origin[2] + k * pitch[2]];
            let host_origin = [0, 0, k * extent[2]];
            let region = [extent[0] * sz, extent[1], extent[2]];
            unsafe {
                queue.enqueue_write_buffer_rect(
                    &mut self.buf,
                    CL_BLOCKING,
                    dev_origin.as_ptr(),
                    host_origin.as_ptr(),
                    region.as_ptr(),
                    pitch[0] * sz,
                    pitch[0] * pitch[1] * sz,
                    extent[0] * sz,
                    extent[0] * extent[1] * sz,
                    data.as_ptr() as *mut std::ffi::c_void,
                    &[],
                )
            }
            .map_err(cl_err("writing a lattice block"))?;
        }
        Ok(())
    }

    /// The inverse of [`write_blocks`](Self::write_blocks).
    pub fn read_blocks(
        &self,
        queue: &CommandQueue,
        fields: usize,
        extent: [usize; 3],
        pitch: [usize; 3],
        origin: [usize; 3],
    ) -> Result<Vec<T>> {
        let sz = std::mem::size_of::<T>();
        let host_block: usize = extent.iter().product();
        let mut out = vec![T::zeroed(); fields * host_block];
        for k in 0..fields {
            let dev_origin = [origin[0] * sz, origin[1], origin[2] + k * pitch[2]];
            let host_origin = [0, 0, k * extent[2]];
            let region = [extent[0] * sz, extent[1], extent[2]];
            unsafe {
                queue.enqueue_read_buffer_rect(
                    &self.buf,
                    CL_BLOCKING,
                    dev_origin.as_ptr(),
                    host_origin.as_ptr(),
                    region.as_ptr(),
                    pitch[0] * sz,
                    pitch[0] * pitch[1] * sz,
                    extent[0] * sz,
                    extent[0] * extent[1] * sz,
                    out.as_mut_ptr() as *mut std::ffi::c_void,
                    &[],
                )
            }
            .map_err(cl_err("reading a lattice block"))?;
        }
        Ok(out)
    }

    /// Fills the whole buffer with `value`.
    pub fn fill(&mut self, queue: &CommandQueue, value: T) -> Result<()> {
        if self.len == 0 {
            return Ok(());
        }
        unsafe {
            queue.enqueue_fill_buffer(
                &mut self.buf,
                &[value],
                0,
                self.len * std::mem::size_of::<T>(),
                &[],
            )
        }
        .map_err(cl_err("filling a device buffer"))?;
        Ok(())
    }

    pub fn raw(&self) -> &Buffer<T> {
        &self.buf
    }
}
