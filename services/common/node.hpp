#pragma once
// A service's DDS participant, built from the Fast DDS XML profiles of
// deploy/profiles/, with its topics, writers and readers.
//
// Profiles file, first found: --profile FILE; FASTRTPS_DEFAULT_PROFILES_FILE
// (loaded by Fast DDS itself); twin_profiles.xml next to the executable; the
// source tree's deploy/profiles/twin.xml. Participant profile: --participant NAME
// (default "local"). Domain: --domain N, else TWIN_DOMAIN_ID, else 0.
#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <string_view>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include "services/common/topics.hpp"

namespace CLI {
class App;
}

namespace twin::dds {

struct NodeOptions {
  std::string service_name;        // participant name, e.g. "twin-ingest"
  std::string profiles_file;       // "" -> search as described above
  std::string participant_profile = "local";
  int domain = -1;                 // -1 -> TWIN_DOMAIN_ID or 0
};

// Adds --profile, --participant and --domain to a command line.
void add_node_options(CLI::App& app, NodeOptions& options);

// Thrown when a profile or entity cannot be created; the message says which and why.
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Node {
 public:
  explicit Node(const NodeOptions& options);
  ~Node();  // deletes every entity it created
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  // A writer for a topic of the twin, with the topic's profile (or `profile`).
  // raw: the writer takes RawSample (serialized bytes) instead of the generated type.
  eprosima::fastdds::dds::DataWriter* writer(std::string_view topic, bool raw = false, std::string_view profile = {});
  eprosima::fastdds::dds::DataReader* reader(std::string_view topic, eprosima::fastdds::dds::DataReaderListener* listener,
                                             bool raw = false, std::string_view profile = {});

  eprosima::fastdds::dds::DomainParticipant* participant() { return participant_; }
  const std::string& service_name() const { return service_name_; }
  int domain() const { return domain_; }
  const std::string& profiles_file() const { return profiles_file_; }

 private:
  eprosima::fastdds::dds::Topic* topic(const TopicInfo& info, bool raw);

  std::string service_name_;
  std::string profiles_file_;
  int domain_ = 0;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;
  // One type registration per type name: raw and generated share a name, so a node
  // uses either the raw or the generated support of a type, not both.
  std::map<std::string, bool, std::less<>> type_is_raw_;
  std::map<std::string, eprosima::fastdds::dds::Topic*, std::less<>> topics_;
};

// Ends the process with `status`: flushes the logs and stdio and, once no Node is left
// (every participant deleted, so its peers saw it leave), exits without the static
// destructors. Fast DDS 2.9's DomainParticipantFactory destructor sleeps 100 ms at exit
// with nothing left to do: a tenth of a second at the end of every service, 9 % of a
// replay of the car's 14 s at full speed. For a service's main, after its work is done.
[[noreturn]] void exit_process(int status);

// Blocks until `writer` has at least `count` matched readers or `timeout` passes.
bool wait_for_readers(eprosima::fastdds::dds::DataWriter* writer, int count, std::chrono::milliseconds timeout,
                      const std::function<bool()>& stop);

// Writes, retrying while the history is full (KEEP_ALL flow control) until written,
// `stop()` says stop, or an error. Returns the last return code.
eprosima::fastrtps::types::ReturnCode_t write_blocking(eprosima::fastdds::dds::DataWriter* writer, void* sample,
                                                        std::int64_t source_time_ns, const std::function<bool()>& stop);

}  // namespace twin::dds
