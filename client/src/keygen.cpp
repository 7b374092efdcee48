// `powdem keygen NAME [--force]`: a CURVE key pair in NAME.key (secret, created 0600) and
// NAME.pub; an existing pair is refused unless --force (proto::write_keypair).
#include <cstdio>
#include "client.hpp"

namespace powdem::client {

int cmd_keygen(const std::string& base, bool force) {
  try {
    const auto keys = proto::generate_keypair();
    proto::write_keypair(base, keys, force);
    std::printf("%s.key (secret: keep it on this host)\n%s.pub (public: give it to the coordinator's --clients or --workers)\n",
                base.c_str(), base.c_str());
    return kOk;
  } catch (const std::runtime_error& e) {
    throw ClientError(kError, e.what());
  }
}

}  // namespace powdem::client
