#include "runtime/sequence.hpp"

#include <algorithm>
#include <atomic>

#include "core/error.hpp"
#include "runtime/kernel.hpp"
#include "runtime/profiler.hpp"
#include "runtime/vk_check.hpp"

namespace casg::vk {
namespace {

// A pool's room: sets and descriptors both run out (a 13-binding kernel takes 13 of 2048), so
// a pool is full when either does.
constexpr uint32_t kSetsPerPool = 256;
constexpr uint32_t kDescriptorsPerPool = 2048;
constexpr uint32_t kMaxTimedDispatches = 16383;  // later dispatches go untimed

// Commands are dispatches and transfers (fills, copies): a barrier orders both against both.
constexpr VkPipelineStageFlags kStages =
    VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
constexpr VkAccessFlags kAccess = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT |
                                  VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;

uint64_t next_sequence_id() {
  static std::atomic<uint64_t> next{1};
  return next++;
}

}  // namespace

Sequence::Sequence(Device& device)
    : device_(device), timing_(profiling_enabled()), id_(next_sequence_id()) {
  VkCommandBufferAllocateInfo ai{VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO};
  ai.commandPool = device.command_pool();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  vk_check(vkAllocateCommandBuffers(device.handle(), &ai, &cmd_), "vkAllocateCommandBuffers");
}

Sequence::~Sequence() {
  VkDevice dev = device_.handle();
  vkFreeCommandBuffers(dev, device_.command_pool(), 1, &cmd_);
  for (VkDescriptorPool p : pools_) vkDestroyDescriptorPool(dev, p, nullptr);
  for (VkBufferView v : views_) vkDestroyBufferView(dev, v, nullptr);
  if (queries_) vkDestroyQueryPool(dev, queries_, nullptr);
}

void Sequence::enable_timing(bool on) {
  check(state_ == State::empty, "Sequence::enable_timing must come before the first dispatch");
  timing_ = on && device_.timestamps_supported();
}

void Sequence::begin(const char* what, const std::string& kernel) {
  check(state_ != State::finished, [&] {
    return std::string("Sequence: ") + what + kernel + " after submit(); call reset() to re-record";
  });
  if (state_ != State::empty) return;
  VkCommandBufferBeginInfo bi{VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO};
  vk_check(vkBeginCommandBuffer(cmd_, &bi), "vkBeginCommandBuffer");
  state_ = State::recording;
  if (!timing_) return;
  const uint32_t need = kMaxTimedDispatches + 1;
  if (!queries_) {
    VkQueryPoolCreateInfo qi{VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO};
    qi.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qi.queryCount = need;
    vk_check(vkCreateQueryPool(device_.handle(), &qi, nullptr, &queries_), "vkCreateQueryPool");
    query_capacity_ = need;
  }
  vkCmdResetQueryPool(cmd_, queries_, 0, query_capacity_);
  vkCmdWriteTimestamp(cmd_, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, queries_, 0);
}

VkDescriptorSet Sequence::allocate_set(VkDescriptorSetLayout layout, uint32_t descriptors) {
  check(descriptors <= kDescriptorsPerPool, "Sequence: a kernel of more than 2048 buffers");
  if (sets_in_pool_ == kSetsPerPool || descriptors_in_pool_ + descriptors > kDescriptorsPerPool) {
    ++pool_index_;
    sets_in_pool_ = 0;
    descriptors_in_pool_ = 0;
  }
  if (pool_index_ == pools_.size()) {
    const VkDescriptorPoolSize sizes[2] = {
        {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kDescriptorsPerPool},
        {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, kDescriptorsPerPool}};
    VkDescriptorPoolCreateInfo pi{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
    pi.maxSets = kSetsPerPool;
    pi.poolSizeCount = 2;
    pi.pPoolSizes = sizes;
    VkDescriptorPool pool;
    vk_check(vkCreateDescriptorPool(device_.handle(), &pi, nullptr, &pool),
             "vkCreateDescriptorPool");
    pools_.push_back(pool);
  }
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = pools_[pool_index_];
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &layout;
  VkDescriptorSet set;
  vk_check(vkAllocateDescriptorSets(device_.handle(), &ai, &set), "vkAllocateDescriptorSets");
  ++sets_in_pool_;
  descriptors_in_pool_ += descriptors;
  return set;
}

void Sequence::barrier(VkCommandBuffer cmd) {
  VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
  mb.srcAccessMask = kAccess;
  mb.dstAccessMask = kAccess;
  vkCmdPipelineBarrier(cmd, kStages, kStages, 0, 1, &mb, 0, nullptr, 0, nullptr);
  written_.clear();
  read_.clear();
  ++barriers_;
}

// A buffer the shader may write but bound as `in` would be left out of the written ranges, and
// the next reader would get no barrier: every argument must agree with the SPIR-V's
// NonWritable / NonReadable decorations (GLSL readonly / writeonly). `out` on a binding the
// shader may also read is allowed: kernels such as gemm read it only in some modes (beta).
void Sequence::check_declared_access(const Kernel& kernel, uint32_t binding, Access access) {
  if (access == Access::unused || access == Access::mode_read) return;
  const BindingAccess& d = kernel.access(binding);
  const char* problem = nullptr;
  if (d.texels && access != Access::read)
    problem = "is a texel buffer, which is read only: bind it in";
  else if (access == Access::read && !d.non_writable)
    problem = "is bound as in, but the shader may write it (declare it readonly, or bind it out)";
  else if (access != Access::read && d.non_writable)
    problem = "is bound as out, but the shader declares it readonly";
  else if (access == Access::read_write && d.non_readable)
    problem = "is bound as inout, but the shader declares it writeonly";
  if (problem)
    fail("kernel " + kernel.name() + ": buffer " + std::to_string(binding) + " " + problem);
}

void Sequence::order_after_hazards(const Arg* args, size_t count) {
  bool hazard = false;
  std::vector<Range> ranges(count);
  for (size_t i = 0; i < count; ++i) {
    if (args[i].access == Access::unused) continue;
    const Buffer& b = args[i].buffer;
    ranges[i] = {b.block_id(), b.offset(), b.offset() + b.size()};
    const bool writes = args[i].access == Access::write || args[i].access == Access::read_write;
    for (const Range& w : written_) hazard |= ranges[i].overlaps(w);  // RAW, WAW
    if (writes)
      for (const Range& r : read_) hazard |= ranges[i].overlaps(r);  // WAR
  }
  if (hazard) barrier(cmd_);
  for (size_t i = 0; i < count; ++i) {
    held_.push_back(args[i].buffer);
    if (args[i].access == Access::unused) continue;
    const Access a = args[i].access;
    if (a != Access::write) read_.push_back(ranges[i]);
    if (a == Access::write || a == Access::read_write) written_.push_back(ranges[i]);
  }
}

void Sequence::recorded(std::string name, Work work, VkPipelineStageFlagBits stage) {
  commands_.push_back({std::move(name), work});
  if (timing_ && commands_.size() + 1 < query_capacity_)
    vkCmdWriteTimestamp(cmd_, stage, queries_, static_cast<uint32_t>(commands_.size()));
}

void Sequence::dispatch_raw(Kernel& kernel, const Arg* args, size_t arg_count, const void* push,
                            size_t push_bytes, Groups groups, Work work) {
  // Every dispatch passes these: the messages are built only on failure.
  check(arg_count == kernel.binding_count(), [&] {
    return "kernel " + kernel.name() + " takes " + std::to_string(kernel.binding_count()) +
           " buffers, got " + std::to_string(arg_count);
  });
  check(push_bytes <= kernel.push_constant_bytes(), [&] {
    return "kernel " + kernel.name() + ": push constants of " + std::to_string(push_bytes) +
           " bytes exceed 128";
  });
  const auto& lim = device_.limits();
  check(groups.x <= lim.maxComputeWorkGroupCount[0] &&
            groups.y <= lim.maxComputeWorkGroupCount[1] &&
            groups.z <= lim.maxComputeWorkGroupCount[2],
        [&] { return "kernel " + kernel.name() + ": workgroup count exceeds the device limit"; });
  std::vector<VkDescriptorBufferInfo> infos(arg_count);
  for (size_t i = 0; i < arg_count; ++i) {
    const Buffer& b = args[i].buffer;
    check(b.valid(), [&] {
      return "kernel " + kernel.name() + ": buffer argument " + std::to_string(i) +
             " is not allocated";
    });
    if (kernel.access(static_cast<uint32_t>(i)).texels)
      check_texels(kernel, i, b);
    else
      check(b.size() <= device_.info().max_storage_buffer_range, [&] {
        return "kernel " + kernel.name() + ": a " + std::to_string(b.size()) +
               "-byte buffer exceeds maxStorageBufferRange";
      });
    infos[i] = {b.handle(), b.offset(), std::max<VkDeviceSize>(b.size(), 4)};
    check_declared_access(kernel, static_cast<uint32_t>(i), args[i].access);
  }
  if (groups.x == 0 || groups.y == 0 || groups.z == 0) return;  // nothing to do
  begin("dispatch of ", kernel.name());
  order_after_hazards(args, arg_count);
  std::vector<VkBufferView> views(arg_count, VK_NULL_HANDLE);
  for (size_t i = 0; i < arg_count; ++i)
    if (kernel.access(static_cast<uint32_t>(i)).texels) views[i] = texel_view(args[i].buffer);

  VkDescriptorSet set = allocate_set(kernel.set_layout(), kernel.binding_count());
  std::vector<VkWriteDescriptorSet> writes(arg_count);
  for (size_t i = 0; i < arg_count; ++i) {
    writes[i] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[i].dstSet = set;
    writes[i].dstBinding = static_cast<uint32_t>(i);
    writes[i].descriptorCount = 1;
    if (views[i]) {
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
      writes[i].pTexelBufferView = &views[i];
    } else {
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      writes[i].pBufferInfo = &infos[i];
    }
  }
  vkUpdateDescriptorSets(device_.handle(), static_cast<uint32_t>(writes.size()), writes.data(), 0,
                         nullptr);
  vkCmdBindPipeline(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, kernel.pipeline());
  vkCmdBindDescriptorSets(cmd_, VK_PIPELINE_BIND_POINT_COMPUTE, kernel.layout(), 0, 1, &set, 0,
                          nullptr);
  if (push_bytes)
    vkCmdPushConstants(cmd_, kernel.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0,
                       static_cast<uint32_t>(push_bytes), push);
  vkCmdDispatch(cmd_, groups.x, groups.y, groups.z);
  ++dispatches_;
  recorded(kernel.name(), work, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT);
}

void Sequence::check_texels(const Kernel& kernel, size_t binding, const Buffer& b) const {
  if (const char* problem = device_.texel_problem(b))
    fail("kernel " + kernel.name() + ": texel buffer " + std::to_string(binding) + " (" +
         std::to_string(b.size()) + " bytes at offset " + std::to_string(b.offset()) + ") " +
         problem);
}

VkBufferView Sequence::texel_view(const Buffer& b) {
  VkBufferViewCreateInfo vi{VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO};
  vi.buffer = b.handle();
  vi.format = kTexelFormat;
  vi.offset = b.offset();
  vi.range = b.size();
  VkBufferView view;
  vk_check(vkCreateBufferView(device_.handle(), &vi, nullptr, &view), "vkCreateBufferView");
  views_.push_back(view);  // the recorded command reads through it until reset()
  return view;
}

void Sequence::fill(const Buffer& dst, uint32_t word) {
  check(dst.valid(), "Sequence::fill: the buffer is not allocated");
  check(dst.offset() % 4 == 0 && dst.size() % 4 == 0, [&] {
    return "Sequence::fill: " + std::to_string(dst.size()) + " bytes at offset " +
           std::to_string(dst.offset()) + " are not whole 4-byte words";
  });
  if (dst.size() == 0) return;
  begin("fill");
  const Arg arg = out(dst);
  order_after_hazards(&arg, 1);
  vkCmdFillBuffer(cmd_, dst.handle(), dst.offset(), dst.size(), word);
  recorded("fill", {0, static_cast<double>(dst.size())}, VK_PIPELINE_STAGE_TRANSFER_BIT);
}

void Sequence::copy(const Buffer& src, const Buffer& dst, size_t bytes, size_t src_offset,
                    size_t dst_offset) {
  check(src.valid() && dst.valid(), "Sequence::copy: a buffer is not allocated");
  check(src_offset + bytes <= src.size() && dst_offset + bytes <= dst.size(), [&] {
    return "Sequence::copy: " + std::to_string(bytes) + " bytes do not fit the " +
           std::to_string(src.size()) + "-byte source at " + std::to_string(src_offset) +
           " or the " + std::to_string(dst.size()) + "-byte destination at " +
           std::to_string(dst_offset);
  });
  if (bytes == 0) return;
  begin("copy");
  const Arg args[2] = {in(src), out(dst)};  // whole buffers: a conservative hazard range
  order_after_hazards(args, 2);
  const VkBufferCopy region{src.offset() + src_offset, dst.offset() + dst_offset, bytes};
  vkCmdCopyBuffer(cmd_, src.handle(), dst.handle(), 1, &region);
  recorded("copy", {0, 2.0 * bytes}, VK_PIPELINE_STAGE_TRANSFER_BIT);
}

void Sequence::submit() {
  if (state_ == State::empty) return;  // nothing recorded
  if (state_ == State::recording) {
    // Make the results visible to the host and to whatever the next submission runs.
    VkMemoryBarrier mb{VK_STRUCTURE_TYPE_MEMORY_BARRIER};
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT | kAccess;
    vkCmdPipelineBarrier(cmd_, kStages, VK_PIPELINE_STAGE_HOST_BIT | kStages, 0, 1, &mb, 0, nullptr,
                         0, nullptr);
    vk_check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
    state_ = State::finished;
  }
  device_.submit_and_wait(cmd_);
  if (!timing_) return;
  const uint32_t n = static_cast<uint32_t>(std::min<size_t>(commands_.size() + 1, query_capacity_));
  std::vector<uint64_t> ticks(n);
  vk_check(
      vkGetQueryPoolResults(device_.handle(), queries_, 0, n, n * sizeof(uint64_t), ticks.data(),
                            sizeof(uint64_t), VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT),
      "vkGetQueryPoolResults");
  const double us_per_tick = device_.limits().timestampPeriod / 1000.0;
  timings_.clear();
  for (uint32_t i = 1; i < n; ++i)
    timings_.push_back({commands_[i - 1].name, ticks[i - 1] * us_per_tick,
                        (ticks[i] - ticks[i - 1]) * us_per_tick, commands_[i - 1].work, id_});
  if (profiling_enabled()) profile_add(timings_);
}

void Sequence::reset() {
  vk_check(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer");
  for (VkDescriptorPool p : pools_) vkResetDescriptorPool(device_.handle(), p, 0);
  for (VkBufferView v : views_) vkDestroyBufferView(device_.handle(), v, nullptr);
  views_.clear();
  pool_index_ = 0;
  sets_in_pool_ = 0;
  descriptors_in_pool_ = 0;
  state_ = State::empty;
  written_.clear();
  read_.clear();
  held_.clear();
  commands_.clear();
  timings_.clear();
  dispatches_ = 0;
  barriers_ = 0;
}

}  // namespace casg::vk
