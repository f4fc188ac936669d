#pragma once
// Inside idl/: DDS-Security (the OMG built-in plugins that Fast DDS 2.9 carries: PKI-DH
// authentication, Access-Permissions, AES-GCM-GMAC) for one participant, from a folder made by
// deploy/security/make-pki.sh. docs/security.md has the files, the roles and rotation.
//
// Fast DDS reports a bad certificate, a key that does not match, an unsigned document or an
// expired grant only in its own log, and then either refuses the participant with no reason or,
// for a remote peer, silently never matches it. So the folder is checked here first, with
// OpenSSL, the way the plugins will check it, and what is wrong is said in one line that names
// the file.

#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <string>

namespace sprayplan::dist {

/// A participant's security folder: the file names make-pki.sh writes.
struct SecurityFolder {
  std::string dir;
  std::string identity_ca = "identity_ca.pem";        // the CA that signs every identity of the cell
  std::string certificate = "cert.pem";               // this participant's identity
  std::string private_key = "key.pem";                // its key (mode 0600)
  std::string permissions_ca = "permissions_ca.pem";  // the CA that signs governance and permissions
  std::string governance = "governance.p7s";          // S/MIME-signed governance document
  std::string permissions = "permissions.p7s";        // S/MIME-signed permissions of this identity
  std::string subject;                                // the certificate's subject, RFC 2253 ("CN=worker-1,O=sprayplan")
  std::string path(const std::string& file) const { return dir + "/" + file; }
};

/// Checks the folder: every file present and readable; both CA certificates and the identity
/// certificate PEM and within their validity; the identity signed by the identity CA; the key
/// the certificate's; both documents signed by the permissions CA; the permissions holding a
/// grant for the certificate's subject that is valid now. Throws environment_error (exit 4) with
/// one line naming the file and what is wrong.
SecurityFolder check_security_folder(const std::string& dir);

/// Turns on the three built-in plugins with the folder's files (absolute file: URIs).
void add_security(const SecurityFolder& folder, eprosima::fastdds::dds::DomainParticipantQos& qos);

/// The listener of a secure participant: one warning on stderr for each remote participant that
/// fails authentication (its GUID prefix, once), which Fast DDS reports nowhere else. Shared by
/// every participant of the process; lives as long as the process.
eprosima::fastdds::dds::DomainParticipantListener* security_listener();

/// Remote participants refused by authentication in this process so far.
long refused_participants();

}  // namespace sprayplan::dist
