#include "cl_device.hpp"
#include "engine_impl.hpp"

namespace pathkd {

Engine::Impl::Impl(const EngineOptions& options) {
  detail::ChosenDevice chosen = detail::choose_device(options.device);
  try {
    device = chosen.device;
    info = chosen.info;
    context = cl::Context(device);
    queue = cl::CommandQueue(context, device);
    programs = std::make_unique<detail::ProgramCache>(context, device);
    trace_buffers = std::make_unique<detail::TraceBufferPool>(context);
    trace_scratch = std::make_unique<detail::BufferPool>(context);
  } catch (const cl::Error& e) {
    detail::rethrow_cl_error(e, "opening device " + info.name);
  }
  // Build every program now, once: a first compile costs about a second on
  // PoCL, which must not land on the first frame.
  for (const char* file : {"bounds.cl", "morton.cl", "scan.cl", "tree.cl", "regions.cl",
                           "references.cl", "ray_order.cl"}) {
    programs->get(file);
  }
  programs->get("radix_sort.cl", "-DRADIX_BITS=8");
  trace_program =
      programs->get({"triangle_test.cl", "trace_kd.cl", "trace_bvh.cl", "trace_instances.cl"});
  programs->get("bvh.cl");
  const std::vector<std::string> packet_files = {"triangle_test.cl",    "trace_kd.cl",
                                                 "trace_bvh.cl",        "packet.cl",
                                                 "trace_bvh_packet.cl", "trace_kd_packet.cl"};
  packet8_program = programs->get(packet_files, "-DPATHKD_PACKET=8");
  packet16_program = programs->get(packet_files, "-DPATHKD_PACKET=16");
}

Engine::Engine(const EngineOptions& options) : impl_(std::make_unique<Impl>(options)) {}
Engine::~Engine() = default;

const DeviceInfo& Engine::device() const { return impl_->info; }

}  // namespace pathkd
