//! Kernel cost without a GPU (issue 27; BENCHMARKS.md, "Kernel cost"): each
//! entry point of the lane kernel, as the host assembles it, compiled on a
//! Vulkan device with the driver's statistics from
//! `VK_KHR_pipeline_executable_properties` (registers, spills, scratch,
//! instructions). With Mesa's RADV and `RADV_FORCE_FAMILY=navi21` that device
//! is AMD's production compiler (ACO) on a null winsys: no GPU is needed.
//!
//!   RADV_FORCE_FAMILY=navi21 cargo run --release --example kernel_cost [-- DEVICE [WORKGROUP]]
//!
//! DEVICE is a substring of the device name (default "NAVI"); WORKGROUP the
//! kernel's `WORKGROUP_SIZE` override (default 64, the config's default).
//! Prints one Markdown table and exits non-zero when no device matches.

use ash::vk;
use std::error::Error;
use std::ffi::{CStr, CString};

const ENTRY_POINTS: [&str; 4] = ["lane_init", "lane_main", "hybrid_init", "hybrid_main"];

/// The statistics shown, by the names RADV gives them.
const SHOWN: [&str; 8] = [
    "VGPRs",
    "Pre-Sched VGPRs",
    "SGPRs",
    "Spilled VGPRs",
    "Spilled SGPRs",
    "Scratch size",
    "Instructions",
    "Subgroups per SIMD",
];

type Result<T> = std::result::Result<T, Box<dyn Error>>;

/// The kernel as SPIR-V for one entry point, with the workgroup size set.
fn spirv(entry: &str, workgroup: u32) -> Result<(Vec<u32>, naga::Module)> {
    let module = naga::front::wgsl::parse_str(tractor_sweep::gpu::LANE_WGSL)?;
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)?;
    let mut constants = naga::back::PipelineConstants::default();
    constants.insert("WORKGROUP_SIZE".into(), f64::from(workgroup));
    let stage = Some((naga::ShaderStage::Compute, entry));
    let (module, info) =
        naga::back::pipeline_constants::process_overrides(&module, &info, stage, &constants)?;
    let options = naga::back::spv::Options {
        lang_version: (1, 3),
        ..Default::default()
    };
    let pipeline = naga::back::spv::PipelineOptions {
        shader_stage: naga::ShaderStage::Compute,
        entry_point: entry.into(),
    };
    let words = naga::back::spv::write_vec(&module, &info, &options, Some(&pipeline))?;
    Ok((words, module.into_owned()))
}

/// The descriptor bindings of group 0, read from the module (no hand table).
fn bindings(module: &naga::Module) -> Vec<vk::DescriptorSetLayoutBinding<'static>> {
    let mut out = Vec::new();
    for (_, var) in module.global_variables.iter() {
        let Some(b) = &var.binding else { continue };
        let kind = match var.space {
            naga::AddressSpace::Uniform => vk::DescriptorType::UNIFORM_BUFFER,
            naga::AddressSpace::Storage { .. } => vk::DescriptorType::STORAGE_BUFFER,
            _ => match module.types[var.ty].inner {
                naga::TypeInner::Image {
                    class: naga::ImageClass::Storage { .. },
                    ..
                } => vk::DescriptorType::STORAGE_IMAGE,
                naga::TypeInner::Image { .. } => vk::DescriptorType::SAMPLED_IMAGE,
                _ => vk::DescriptorType::SAMPLER,
            },
        };
        out.push(
            vk::DescriptorSetLayoutBinding::default()
                .binding(b.binding)
                .descriptor_type(kind)
                .descriptor_count(1)
                .stage_flags(vk::ShaderStageFlags::COMPUTE),
        );
    }
    out
}

struct Gpu {
    _entry: ash::Entry,
    instance: ash::Instance,
    device: ash::Device,
    stats: ash::khr::pipeline_executable_properties::Device,
    name: String,
}

/// The first device whose name contains `pick`, with pipeline statistics on.
fn open(pick: &str) -> Result<Gpu> {
    let entry = unsafe { ash::Entry::load()? };
    let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_2);
    let instance = unsafe {
        entry.create_instance(
            &vk::InstanceCreateInfo::default().application_info(&app),
            None,
        )?
    };
    let mut chosen = None;
    for pd in unsafe { instance.enumerate_physical_devices()? } {
        let props = unsafe { instance.get_physical_device_properties(pd) };
        let name = unsafe { CStr::from_ptr(props.device_name.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        eprintln!("device: {name}");
        if chosen.is_none() && name.contains(pick) {
            chosen = Some((pd, name));
        }
    }
    let Some((pd, name)) = chosen else {
        return Err(format!(
            "no Vulkan device name contains '{pick}' (RADV's null device: RADV_FORCE_FAMILY=navi21 with \
             mesa-vulkan-drivers installed)"
        )
        .into());
    };
    let priorities = [1.0f32];
    let family = unsafe { instance.get_physical_device_queue_family_properties(pd) }
        .iter()
        .position(|q| q.queue_flags.contains(vk::QueueFlags::COMPUTE))
        .ok_or("no compute queue")? as u32;
    let queues = [vk::DeviceQueueCreateInfo::default()
        .queue_family_index(family)
        .queue_priorities(&priorities)];
    let extensions = [ash::khr::pipeline_executable_properties::NAME.as_ptr()];
    let mut feature = vk::PhysicalDevicePipelineExecutablePropertiesFeaturesKHR::default()
        .pipeline_executable_info(true);
    let info = vk::DeviceCreateInfo::default()
        .queue_create_infos(&queues)
        .enabled_extension_names(&extensions)
        .push_next(&mut feature);
    let device = unsafe { instance.create_device(pd, &info, None) }
        .map_err(|e| format!("{name}: no VK_KHR_pipeline_executable_properties ({e})"))?;
    let stats = ash::khr::pipeline_executable_properties::Device::new(&instance, &device);
    Ok(Gpu {
        _entry: entry,
        instance,
        device,
        stats,
        name,
    })
}

/// One entry point's statistics: (name, value) in the driver's order.
fn cost(gpu: &Gpu, entry: &str, workgroup: u32) -> Result<Vec<(String, String)>> {
    let (words, module) = spirv(entry, workgroup)?;
    let d = &gpu.device;
    let shader = unsafe {
        d.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)?
    };
    let binds = bindings(&module);
    let set = unsafe {
        d.create_descriptor_set_layout(
            &vk::DescriptorSetLayoutCreateInfo::default().bindings(&binds),
            None,
        )?
    };
    let sets = [set];
    let layout = unsafe {
        d.create_pipeline_layout(
            &vk::PipelineLayoutCreateInfo::default().set_layouts(&sets),
            None,
        )?
    };
    let name = CString::new(entry)?;
    let stage = vk::PipelineShaderStageCreateInfo::default()
        .stage(vk::ShaderStageFlags::COMPUTE)
        .module(shader)
        .name(&name);
    let create = [vk::ComputePipelineCreateInfo::default()
        .flags(vk::PipelineCreateFlags::CAPTURE_STATISTICS_KHR)
        .stage(stage)
        .layout(layout)];
    let pipeline = unsafe { d.create_compute_pipelines(vk::PipelineCache::null(), &create, None) }
        .map_err(|(_, e)| format!("{entry}: pipeline: {e}"))?[0];
    let executable = vk::PipelineExecutableInfoKHR::default()
        .pipeline(pipeline)
        .executable_index(0);
    let mut out = Vec::new();
    for s in unsafe { gpu.stats.get_pipeline_executable_statistics(&executable)? } {
        let key = unsafe { CStr::from_ptr(s.name.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        let value = unsafe {
            match s.format {
                vk::PipelineExecutableStatisticFormatKHR::BOOL32 => s.value.b32.to_string(),
                vk::PipelineExecutableStatisticFormatKHR::INT64 => s.value.i64.to_string(),
                vk::PipelineExecutableStatisticFormatKHR::UINT64 => s.value.u64.to_string(),
                vk::PipelineExecutableStatisticFormatKHR::FLOAT64 => format!("{:.3}", s.value.f64),
                _ => "?".into(),
            }
        };
        out.push((key, value));
    }
    unsafe {
        d.destroy_pipeline(pipeline, None);
        d.destroy_pipeline_layout(layout, None);
        d.destroy_descriptor_set_layout(set, None);
        d.destroy_shader_module(shader, None);
    }
    Ok(out)
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let pick = args.first().map_or("NAVI", String::as_str);
    let workgroup: u32 = args.get(1).map_or(Ok(64), |w| w.parse())?;
    let gpu = open(pick)?;
    println!("Kernel cost on {} (workgroup {workgroup}):\n", gpu.name);
    println!("| entry point | {} |", SHOWN.join(" | "));
    println!("|---|{}", "---|".repeat(SHOWN.len()));
    let mut all = Vec::new();
    for entry in ENTRY_POINTS {
        let stats = cost(&gpu, entry, workgroup)?;
        let cell = |k: &str| {
            stats
                .iter()
                .find(|(n, _)| n == k)
                .map_or("–".to_string(), |(_, v)| v.clone())
        };
        let cells: Vec<String> = SHOWN.iter().map(|k| cell(k)).collect();
        println!("| {entry} | {} |", cells.join(" | "));
        all.push((entry, stats));
    }
    for (entry, stats) in all {
        let line: Vec<String> = stats.iter().map(|(k, v)| format!("{k} {v}")).collect();
        eprintln!("{entry}: {}", line.join(", "));
    }
    unsafe {
        gpu.device.destroy_device(None);
        gpu.instance.destroy_instance(None);
    }
    Ok(())
}
