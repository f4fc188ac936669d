#pragma once
// Inside idl/: the participant QoS every sprayplan participant of a process starts from (the one
// profile source of the process, dds_transport.cpp), shared by the transport and the service.

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include "dds_transport.h"

namespace sprayplan::dist {

/// The profile's "sprayplan_participant" QoS with the lease of `o`; loads the profile source on
/// first use. Throws environment_error (one line) when it cannot.
eprosima::fastdds::dds::DomainParticipantQos dds_participant_qos(const DdsOptions& o);

}  // namespace sprayplan::dist
