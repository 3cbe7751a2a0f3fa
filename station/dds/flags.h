#pragma once

#include "base/args.h"
#include "dds/entities.h"

namespace tra::station {

/// The DDS domain of `--dds-domain N` (0 .. 232, default 0) and `--dds-interface NAME` (default
/// "lo"; "any" leaves the choice to Cyclone), as serve, dds-echo and dds-send take them.
dds::DomainOptions parse_dds_domain_flags(const Args& args);

}  // namespace tra::station
