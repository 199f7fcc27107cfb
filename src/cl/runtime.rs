//! Platforms, devices and the OpenCL runtime a command creates and hands down.
//!
//! The device is chosen once per process: `--device` (which sets `FORESTCL_DEVICE`) or the
//! environment variable, else the first device that builds the kernels, accelerators before
//! CPU devices. The selector is a
//! global index from `forestcl info` ("1"), a platform:device pair ("0:1"), or part of the
//! device name.

use opencl3::context::Context;
use opencl3::device::{Device, CL_DEVICE_TYPE_ALL};
use opencl3::platform::get_platforms;
use opencl3::program::Program;

use super::cl_err;
use super::program::{build_source, check_layouts, ProgramSpec};
use super::shape::{forced, Shape, Shapes};
use crate::error::{Error, Result};

/// Environment variable naming the device selector.
pub const DEVICE_ENV: &str = "FORESTCL_DEVICE";

#[derive(Clone, Debug, serde::Serialize)]
pub struct DeviceInfo {
    /// Position in the overall list, as `--device` takes it.
    pub index: usize,
    pub platform_index: usize,
    pub device_index: usize,
    pub platform: String,
    pub name: String,
    pub vendor: String,
    pub version: String,
    pub compute_units: u32,
    pub global_mem_bytes: u64,
    pub max_work_group_size: usize,
    /// Preferred multiple of a work-group's size (OpenCL 3.0's device query; otherwise a
    /// built kernel's, filled in by the runtime); 0: unknown.
    pub group_multiple: usize,
    pub local_mem_bytes: u64,
    pub float_vector_width: u32,
    /// A CPU device (PoCL's pthread driver): kernels that stream whole rows per work-item
    /// beat wide launches there (solve/sweep/opencl.rs).
    pub cpu: bool,
    #[serde(skip)]
    id: usize,
}

impl DeviceInfo {
    /// What the kernel shapes are chosen from (cl::shape).
    pub fn facts(&self) -> crate::cl::shape::Facts {
        crate::cl::shape::Facts {
            cpu: self.cpu,
            compute_units: self.compute_units,
            max_group: self.max_work_group_size,
            group_multiple: self.group_multiple,
            local_mem_bytes: self.local_mem_bytes,
            float_width: self.float_vector_width,
        }
    }
}

/// Lists every device of every platform. No platform at all is an error, not an empty list.
pub fn list_devices() -> Result<Vec<DeviceInfo>> {
    let platforms = get_platforms().map_err(|e| Error::NoDevice {
        detail: format!(
            "no OpenCL platform found ({e}); install an ICD such as PoCL \
             (apt-get install pocl-opencl-icd ocl-icd-opencl-dev)"
        ),
    })?;
    let mut out = Vec::new();
    for (pi, p) in platforms.iter().enumerate() {
        let pname = p.name().unwrap_or_else(|_| "?".into());
        let Ok(ids) = p.get_devices(CL_DEVICE_TYPE_ALL) else {
            continue;
        };
        for (di, id) in ids.into_iter().enumerate() {
            let d = Device::new(id);
            out.push(DeviceInfo {
                index: out.len(),
                platform_index: pi,
                device_index: di,
                platform: pname.clone(),
                name: d.name().unwrap_or_default(),
                vendor: d.vendor().unwrap_or_default(),
                version: d.version().unwrap_or_default(),
                compute_units: d.max_compute_units().unwrap_or(0),
                global_mem_bytes: d.global_mem_size().unwrap_or(0),
                max_work_group_size: d.max_work_group_size().unwrap_or(0),
                group_multiple: d.preferred_work_group_size_multiple().unwrap_or(0),
                local_mem_bytes: d.local_mem_size().unwrap_or(0),
                float_vector_width: d.native_vector_width_float().unwrap_or(0),
                cpu: d
                    .dev_type()
                    .is_ok_and(|t| t & opencl3::device::CL_DEVICE_TYPE_CPU != 0),
                id: id as usize,
            });
        }
    }
    if out.is_empty() {
        return Err(Error::NoDevice {
            detail: format!("{} OpenCL platform(s) but no device", platforms.len()),
        });
    }
    Ok(out)
}

/// The devices without a selector is tried in: accelerators (GPUs) first, each kind in the
/// listed order, so a GPU node with PoCL installed beside its driver renders on the GPU.
pub fn in_preference(mut devices: Vec<DeviceInfo>) -> Vec<DeviceInfo> {
    devices.sort_by_key(|d| d.cpu);
    devices
}

/// The devices a node's ranks share out by node-local rank: its accelerators where it has
/// any, else every device.
pub fn rank_pool(devices: &[DeviceInfo]) -> Vec<&DeviceInfo> {
    let accelerators: Vec<&DeviceInfo> = devices.iter().filter(|d| !d.cpu).collect();
    if accelerators.is_empty() {
        devices.iter().collect()
    } else {
        accelerators
    }
}

/// Picks a device by selector (see module docs); `None` or empty picks the first.
pub fn choose(devices: &[DeviceInfo], selector: Option<&str>) -> Result<DeviceInfo> {
    let sel = selector.map(str::trim).unwrap_or("");
    let found = if sel.is_empty() {
        // As Runtime::create tries them: the first accelerator, else the first device.
        devices.iter().min_by_key(|d| d.cpu)
    } else if let Ok(k) = sel.parse::<usize>() {
        devices.get(k)
    } else if let Some((p, d)) = sel
        .split_once(':')
        .and_then(|(p, d)| Some((p.parse::<usize>().ok()?, d.parse::<usize>().ok()?)))
    {
        devices
            .iter()
            .find(|x| x.platform_index == p && x.device_index == d)
    } else {
        let s = sel.to_lowercase();
        devices
            .iter()
            .find(|x| x.name.to_lowercase().contains(&s) || x.platform.to_lowercase().contains(&s))
    };
    found.cloned().ok_or_else(|| {
        let names: Vec<String> = devices
            .iter()
            .map(|d| format!("{}: {}", d.index, d.name))
            .collect();
        Error::invalid(
            "device",
            sel,
            &format!("no such device; available: {}", names.join("; ")),
        )
    })
}

/// The device, its context and the built program.
pub struct Runtime {
    pub info: DeviceInfo,
    /// Each kernel family's shape on this device (super::shape).
    pub shapes: Shapes,
    pub device: Device,
    pub context: Context,
    pub program: Program,
}

impl Runtime {
    /// The device `selector` names (see the module docs), or without one the first device
    /// that builds the program `spec` describes (crate::kernels registers every layer's
    /// parts). A command creates one and hands it down; nothing below the command line keeps
    /// a process-wide one.
    pub fn create(selector: Option<&str>, spec: &ProgramSpec) -> Result<Runtime> {
        spec.check()?;
        // A bad override is refused once, before any program is built.
        let forced = forced()?;
        let devices = list_devices()?;
        if selector.is_some_and(|s| !s.trim().is_empty()) {
            return Self::on(choose(&devices, selector)?, spec, forced);
        }
        let mut failures = Vec::new();
        for info in in_preference(devices) {
            let name = info.name.clone();
            match Self::on(info, spec, forced) {
                Ok(rt) => return Ok(rt),
                Err(e) => failures.push(format!("{name}: {e}")),
            }
        }
        Err(Error::NoDevice {
            detail: failures.join("; "),
        })
    }

    fn on(info: DeviceInfo, spec: &ProgramSpec, forced: Option<Shape>) -> Result<Runtime> {
        let device = Device::new(info.id as _);
        let context = Context::from_device(&device)
            .map_err(cl_err(format!("creating a context on {}", info.name)))?;
        let program = build_source(&context, &device, &spec.source(), &spec.file_names())?;
        let mut info = info;
        if info.group_multiple == 0 {
            // Before OpenCL 3.0 only a kernel tells: the one-ray trace kernel's.
            info.group_multiple = opencl3::kernel::Kernel::create(&program, "rt_closest1")
                .and_then(|k| k.get_work_group_size_multiple(device.id()))
                .unwrap_or(0);
        }
        let rt = Runtime {
            shapes: Shapes::choose(info.facts(), forced),
            info,
            device,
            context,
            program,
        };
        check_layouts(&rt.program, &rt.context, &rt.queue()?, &spec.structs())?;
        Ok(rt)
    }

    /// A new in-order command queue (one per solver, so solvers on threads do not serialise).
    pub fn queue(&self) -> Result<opencl3::command_queue::CommandQueue> {
        #[allow(deprecated)]
        opencl3::command_queue::CommandQueue::create_default(&self.context, 0)
            .map_err(cl_err("creating a command queue"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dev(index: usize, name: &str, cpu: bool) -> DeviceInfo {
        DeviceInfo {
            index,
            platform_index: usize::from(cpu),
            device_index: index,
            platform: if cpu {
                "Portable Computing Language"
            } else {
                "NVIDIA CUDA"
            }
            .into(),
            name: name.into(),
            vendor: String::new(),
            version: String::new(),
            compute_units: 1,
            global_mem_bytes: 1,
            max_work_group_size: 256,
            group_multiple: 0,
            local_mem_bytes: 0,
            float_vector_width: 0,
            cpu,
            id: 0,
        }
    }

    #[test]
    fn accelerators_are_tried_first_and_shared_out_by_rank() {
        let node = vec![
            dev(0, "pthread-cpu", true),
            dev(1, "gpu0", false),
            dev(2, "gpu1", false),
        ];
        let order: Vec<String> = in_preference(node.clone())
            .into_iter()
            .map(|d| d.name)
            .collect();
        assert_eq!(order, ["gpu0", "gpu1", "pthread-cpu"]);
        let pool: Vec<usize> = rank_pool(&node).iter().map(|d| d.index).collect();
        assert_eq!(pool, [1, 2], "the CPU device is left out beside GPUs");
        // A CPU-only node shares out what it has, in the listed order.
        let cpus = vec![dev(0, "a", true), dev(1, "b", true)];
        assert_eq!(rank_pool(&cpus).len(), 2);
        assert_eq!(in_preference(cpus.clone())[0].name, "a");
    }
}
