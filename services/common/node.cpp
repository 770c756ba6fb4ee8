#include "services/common/node.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include <CLI/CLI.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <spdlog/spdlog.h>

#include "services/common/raw_type.hpp"
#include "services/common/type_registry.hpp"

#ifndef TWIN_SOURCE_DIR
#define TWIN_SOURCE_DIR "."
#endif

namespace twin::dds {

namespace {
std::atomic<int> g_live_participants{0};  // Nodes whose participant exists (exit_process)
}  // namespace

using eprosima::fastdds::dds::DomainParticipantFactory;
using eprosima::fastrtps::types::ReturnCode_t;
namespace fs = std::filesystem;

namespace {

fs::path executable_dir() {
  std::error_code ec;
  auto exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path(".") : exe.parent_path();
}

// The profiles file to load, or "" when Fast DDS already loaded one from the environment.
std::string find_profiles_file(const std::string& requested) {
  if (!requested.empty()) {
    if (!fs::exists(requested)) throw DdsError("--profile " + requested + ": no such file");
    return requested;
  }
  if (const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE"); env && *env) return {};
  for (const fs::path& candidate : {executable_dir() / "twin_profiles.xml",
                                   executable_dir() / "../share/twin/profiles/twin.xml",
                                   fs::path(TWIN_SOURCE_DIR) / "deploy/profiles/twin.xml"}) {
    if (fs::exists(candidate)) return fs::weakly_canonical(candidate).string();
  }
  throw DdsError("no Fast DDS profiles file found: pass --profile FILE or set FASTRTPS_DEFAULT_PROFILES_FILE");
}

int default_domain() {
  if (const char* env = std::getenv("TWIN_DOMAIN_ID"); env && *env) return std::atoi(env);
  return 0;
}

}  // namespace

void add_node_options(CLI::App& app, NodeOptions& options) {
  app.add_option("--profile", options.profiles_file,
                 "Fast DDS XML profiles file (default: FASTRTPS_DEFAULT_PROFILES_FILE, else the shipped twin.xml)");
  app.add_option("--participant", options.participant_profile,
                 "participant profile in that file: local (SHM + loopback UDP), shm, udp_loopback, lan")
      ->capture_default_str();
  app.add_option("--domain", options.domain, "DDS domain id (default: TWIN_DOMAIN_ID, else 0)");
}

Node::Node(const NodeOptions& options) : service_name_(options.service_name) {
  auto* factory = DomainParticipantFactory::get_instance();
  profiles_file_ = find_profiles_file(options.profiles_file);
  if (!profiles_file_.empty() && factory->load_XML_profiles_file(profiles_file_) != ReturnCode_t::RETCODE_OK) {
    throw DdsError(profiles_file_ + ": Fast DDS could not load this XML profiles file");
  }
  if (profiles_file_.empty()) profiles_file_ = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  domain_ = options.domain >= 0 ? options.domain : default_domain();

  eprosima::fastdds::dds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options.participant_profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw DdsError(profiles_file_ + ": no participant profile '" + options.participant_profile +
                   "' (shipped: local, shm, udp_loopback, lan)");
  }
  qos.name(service_name_ + "@" + std::to_string(::getpid()));
  participant_ = factory->create_participant(static_cast<eprosima::fastdds::dds::DomainId_t>(domain_), qos);
  if (participant_ == nullptr) {
    throw DdsError("could not create a DDS participant with profile '" + options.participant_profile + "' on domain " +
                   std::to_string(domain_));
  }
  ++g_live_participants;
  publisher_ = participant_->create_publisher(eprosima::fastdds::dds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(eprosima::fastdds::dds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) throw DdsError("could not create publisher/subscriber");
  spdlog::debug("dds: participant '{}' domain {} profile '{}' from {}", service_name_, domain_,
                options.participant_profile, profiles_file_);
}

Node::~Node() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  DomainParticipantFactory::get_instance()->delete_participant(participant_);
  --g_live_participants;
}

void exit_process(int status) {
  spdlog::shutdown();
  eprosima::fastdds::dds::Log::Flush();
  std::fflush(nullptr);
  // (A participant still alive: the factory's destructor deletes it, and its peers see it
  // leave instead of waiting out its lease.)
  if (g_live_participants.load() != 0) std::exit(status);
  std::_Exit(status);
}

eprosima::fastdds::dds::Topic* Node::topic(const TopicInfo& info, bool raw) {
  if (auto it = topics_.find(info.name); it != topics_.end()) {
    if (type_is_raw_.at(std::string(info.type_name)) != raw) {
      throw DdsError(std::string(info.name) + ": a node uses either raw or typed samples of a type, not both");
    }
    return it->second;
  }
  const auto* type = find_type(info.type_name);
  if (type == nullptr) throw DdsError("no type support for " + std::string(info.type_name));
  if (auto it = type_is_raw_.find(info.type_name); it == type_is_raw_.end()) {
    eprosima::fastdds::dds::TypeSupport support(raw ? new RawType(type->make()) : type->make().release());
    if (support.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw DdsError("could not register type " + std::string(info.type_name));
    }
    type_is_raw_.emplace(std::string(info.type_name), raw);
  } else if (it->second != raw) {
    throw DdsError(std::string(info.type_name) + ": a node uses either raw or typed samples of a type, not both");
  }
  auto* t = participant_->create_topic(std::string(info.name), std::string(info.type_name),
                                       eprosima::fastdds::dds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw DdsError("could not create topic " + std::string(info.name));
  topics_.emplace(std::string(info.name), t);
  return t;
}

eprosima::fastdds::dds::DataWriter* Node::writer(std::string_view topic_name, bool raw, std::string_view profile) {
  const auto* info = find_topic(topic_name);
  if (info == nullptr) throw DdsError("unknown topic " + std::string(topic_name));
  auto* t = topic(*info, raw);
  const std::string p(profile.empty() ? info->profile : profile);
  auto* w = publisher_->create_datawriter_with_profile(t, p);
  if (w == nullptr) throw DdsError(std::string(topic_name) + ": could not create a writer with profile '" + p + "'");
  return w;
}

eprosima::fastdds::dds::DataReader* Node::reader(std::string_view topic_name,
                                                 eprosima::fastdds::dds::DataReaderListener* listener, bool raw,
                                                 std::string_view profile) {
  const auto* info = find_topic(topic_name);
  if (info == nullptr) throw DdsError("unknown topic " + std::string(topic_name));
  auto* t = topic(*info, raw);
  const std::string p(profile.empty() ? info->profile : profile);
  eprosima::fastdds::dds::DataReaderQos qos;
  if (subscriber_->get_datareader_qos_from_profile(p, qos) != ReturnCode_t::RETCODE_OK)
    throw DdsError(std::string(topic_name) + ": no reader profile '" + p + "'");
  // Every reader asks for the key hash inline (20 bytes more per sample): without it,
  // Fast DDS computes each keyed sample's instance from its bytes through the type's
  // getKey, a decode of the whole sample (RawType's: a 6 kB twin/state, its 130 names).
  qos.expects_inline_qos(true);
  auto* r = subscriber_->create_datareader(t, qos, listener);
  if (r == nullptr) throw DdsError(std::string(topic_name) + ": could not create a reader with profile '" + p + "'");
  return r;
}

bool wait_for_readers(eprosima::fastdds::dds::DataWriter* writer, int count, std::chrono::milliseconds timeout,
                      const std::function<bool()>& stop) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  eprosima::fastdds::dds::PublicationMatchedStatus status;
  while (true) {
    writer->get_publication_matched_status(status);
    if (status.current_count >= count) return true;
    if (std::chrono::steady_clock::now() >= deadline || (stop && stop())) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

ReturnCode_t write_blocking(eprosima::fastdds::dds::DataWriter* writer, void* sample, std::int64_t source_time_ns,
                            const std::function<bool()>& stop) {
  const eprosima::fastrtps::Time_t stamp(static_cast<int32_t>(source_time_ns / 1000000000),
                                         static_cast<uint32_t>(source_time_ns % 1000000000));
  while (true) {
    // KEEP_ALL: a full history blocks for max_blocking_time and returns TIMEOUT; go on
    // waiting for the slowest reliable reader unless asked to stop.
    const ReturnCode_t rc = writer->write_w_timestamp(sample, eprosima::fastdds::dds::HANDLE_NIL, stamp);
    if (rc != ReturnCode_t::RETCODE_TIMEOUT || (stop && stop())) return rc;
  }
}

}  // namespace twin::dds
