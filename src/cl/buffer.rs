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

    pub fn raw(&self) -> &Buffer<T> {
        &self.buf
    }
}
