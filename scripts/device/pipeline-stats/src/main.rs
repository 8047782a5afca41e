//! Prints the driver's pipeline-executable statistics (registers, local memory, ...) of each
//! compute entry point in the given WGSL files (VK_KHR_pipeline_executable_properties). With
//! `PSTATS_IR=DIR` it also writes the driver's internal representations of each (where the
//! driver gives any) to `DIR/<file>.<entry>.<n>.txt`.
use ash::vk;
use std::ffi::CStr;

fn spirv(path: &str) -> (Vec<u32>, naga::Module) {
    let src = std::fs::read_to_string(path).unwrap();
    let module =
        naga::front::wgsl::parse_str(&src).unwrap_or_else(|e| panic!("{path}: {}", e.emit_to_string(&src)));
    let info =
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .unwrap();
    let policy = naga::proc::BoundsCheckPolicy::Restrict;
    let mut opts = naga::back::spv::Options {
        lang_version: (1, 3),
        bounds_check_policies: naga::proc::BoundsCheckPolicies {
            index: policy,
            buffer: policy,
            image_load: policy,
            binding_array: policy,
        },
        ..Default::default()
    };
    opts.flags.remove(naga::back::spv::WriterFlags::DEBUG);
    if std::env::var("NO_LOOP_BOUND").is_ok() {
        opts.force_loop_bounding = false;
    }
    let words = naga::back::spv::write_vec(&module, &info, &opts, None).unwrap();
    (words, module)
}

fn main() {
    unsafe {
        let entry = ash::Entry::load().expect("vulkan loader");
        let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
        let instance =
            entry.create_instance(&vk::InstanceCreateInfo::default().application_info(&app), None).unwrap();
        let pdevs = instance.enumerate_physical_devices().unwrap();
        let want = std::env::var("PSTATS_DEVICE").unwrap_or_default().to_lowercase();
        let pdev = *pdevs
            .iter()
            .find(|&&p| {
                let props = instance.get_physical_device_properties(p);
                CStr::from_ptr(props.device_name.as_ptr()).to_string_lossy().to_lowercase().contains(&want)
            })
            .expect("device");
        let props = instance.get_physical_device_properties(pdev);
        println!("device: {}", CStr::from_ptr(props.device_name.as_ptr()).to_string_lossy());
        let qf = instance
            .get_physical_device_queue_family_properties(pdev)
            .iter()
            .position(|q| q.queue_flags.contains(vk::QueueFlags::COMPUTE))
            .unwrap() as u32;
        let prio = [1.0];
        let queues = [vk::DeviceQueueCreateInfo::default().queue_family_index(qf).queue_priorities(&prio)];
        let exts = [ash::khr::pipeline_executable_properties::NAME.as_ptr()];
        let mut pep = vk::PhysicalDevicePipelineExecutablePropertiesFeaturesKHR::default()
            .pipeline_executable_info(true);
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default();
        let mut f13 = vk::PhysicalDeviceVulkan13Features::default();
        let mut f2 = vk::PhysicalDeviceFeatures2::default().push_next(&mut f12).push_next(&mut f13);
        instance.get_physical_device_features2(pdev, &mut f2);
        let base = f2.features;
        let mut f12e = f12;
        f12e.p_next = std::ptr::null_mut();
        let mut f13e = f13;
        f13e.p_next = std::ptr::null_mut();
        let info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_extension_names(&exts)
            .enabled_features(&base)
            .push_next(&mut pep)
            .push_next(&mut f12e)
            .push_next(&mut f13e);
        let (device, has_stats) = match instance.create_device(pdev, &info, None) {
            Ok(d) => (d, true),
            Err(e) => {
                println!("no pipeline executable properties ({e}); compiling only");
                let info =
                    vk::DeviceCreateInfo::default().queue_create_infos(&queues).enabled_features(&base);
                (instance.create_device(pdev, &info, None).unwrap(), false)
            }
        };
        let pe = ash::khr::pipeline_executable_properties::Device::new(&instance, &device);
        for path in std::env::args().skip(1) {
            let (words, module) = spirv(&path);
            let shader = device
                .create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None)
                .unwrap();
            let mut groups: Vec<Vec<u32>> = vec![];
            for (_, g) in module.global_variables.iter() {
                if let Some(b) = &g.binding {
                    let gi = b.group as usize;
                    if groups.len() <= gi {
                        groups.resize(gi + 1, vec![]);
                    }
                    groups[gi].push(b.binding);
                }
            }
            let layouts: Vec<_> = groups
                .iter()
                .map(|bs| {
                    let entries: Vec<_> = bs
                        .iter()
                        .map(|&b| {
                            vk::DescriptorSetLayoutBinding::default()
                                .binding(b)
                                .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                                .descriptor_count(1)
                                .stage_flags(vk::ShaderStageFlags::COMPUTE)
                        })
                        .collect();
                    device
                        .create_descriptor_set_layout(
                            &vk::DescriptorSetLayoutCreateInfo::default().bindings(&entries),
                            None,
                        )
                        .unwrap()
                })
                .collect();
            let layout = device
                .create_pipeline_layout(&vk::PipelineLayoutCreateInfo::default().set_layouts(&layouts), None)
                .unwrap();
            for ep in module.entry_points.iter().filter(|e| e.stage == naga::ShaderStage::Compute) {
                let name = std::ffi::CString::new(ep.name.clone()).unwrap();
                let stage = vk::PipelineShaderStageCreateInfo::default()
                    .stage(vk::ShaderStageFlags::COMPUTE)
                    .module(shader)
                    .name(&name);
                let ci = vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout).flags(
                    if has_stats {
                        vk::PipelineCreateFlags::CAPTURE_STATISTICS_KHR
                            | vk::PipelineCreateFlags::CAPTURE_INTERNAL_REPRESENTATIONS_KHR
                    } else {
                        vk::PipelineCreateFlags::empty()
                    },
                );
                let t = std::time::Instant::now();
                let pipe = device
                    .create_compute_pipelines(vk::PipelineCache::null(), &[ci], None)
                    .map_err(|e| e.1)
                    .unwrap()[0];
                let ms = t.elapsed().as_secs_f64() * 1e3;
                if !has_stats {
                    println!("{path}\t{}\tcompile_ms={ms:.0}", ep.name);
                    continue;
                }
                let pinfo = vk::PipelineInfoKHR::default().pipeline(pipe);
                let execs = pe.get_pipeline_executable_properties(&pinfo).unwrap();
                for (i, _) in execs.iter().enumerate() {
                    let einfo =
                        vk::PipelineExecutableInfoKHR::default().pipeline(pipe).executable_index(i as u32);
                    let stats = pe.get_pipeline_executable_statistics(&einfo).unwrap();
                    let mut line = format!("{path}\t{}\tcompile_ms={ms:.0}", ep.name);
                    for s in stats {
                        let n = CStr::from_ptr(s.name.as_ptr()).to_string_lossy();
                        let v = match s.format {
                            vk::PipelineExecutableStatisticFormatKHR::BOOL32 => format!("{}", s.value.b32),
                            vk::PipelineExecutableStatisticFormatKHR::INT64 => format!("{}", s.value.i64),
                            vk::PipelineExecutableStatisticFormatKHR::UINT64 => format!("{}", s.value.u64),
                            _ => format!("{}", s.value.f64),
                        };
                        line += &format!("\t{n}={v}");
                    }
                    println!("{line}");
                    if let Ok(dir) = std::env::var("PSTATS_IR") {
                        write_internal(&pe, &einfo, &dir, &path, &ep.name);
                    }
                }
                device.destroy_pipeline(pipe, None);
            }
        }
    }
}

/// Writes the driver's internal representations of one executable (two calls: sizes, then data).
unsafe fn write_internal(
    pe: &ash::khr::pipeline_executable_properties::Device,
    einfo: &vk::PipelineExecutableInfoKHR,
    dir: &str,
    path: &str,
    entry: &str,
) {
    unsafe {
        let f = pe.fp().get_pipeline_executable_internal_representations_khr;
        let mut count = 0u32;
        let _ = f(pe.device(), einfo, &mut count, std::ptr::null_mut());
        let mut reps = vec![vk::PipelineExecutableInternalRepresentationKHR::default(); count as usize];
        let _ = f(pe.device(), einfo, &mut count, reps.as_mut_ptr());
        let mut bufs: Vec<Vec<u8>> = reps.iter().map(|r| vec![0u8; r.data_size]).collect();
        for (r, b) in reps.iter_mut().zip(bufs.iter_mut()) {
            r.p_data = b.as_mut_ptr().cast();
        }
        let _ = f(pe.device(), einfo, &mut count, reps.as_mut_ptr());
        let base = std::path::Path::new(path).file_name().unwrap().to_string_lossy().into_owned();
        for (n, (r, b)) in reps.iter().zip(&bufs).enumerate() {
            let name = CStr::from_ptr(r.name.as_ptr()).to_string_lossy();
            let text = if r.is_text != 0 { String::from_utf8_lossy(b).into_owned() } else { format!("{} bytes of binary", b.len()) };
            let file = format!("{dir}/{base}.{entry}.{n}.txt");
            std::fs::write(&file, format!("{name}\n{text}")).unwrap();
            println!("internal representation {file}: {name} ({} bytes)", b.len());
        }
        if count == 0 {
            println!("no internal representations of {path} {entry}");
        }
    }
}
