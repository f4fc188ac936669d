#include "dds_security.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <regex>
#include <set>
#include <sstream>
#include <vector>

#include "sprayplan/error.h"

namespace sprayplan::dist {

namespace {

namespace fs = std::filesystem;

template <class T, void (*F)(T*)>
struct Free {
  void operator()(T* p) const { F(p); }
};
using Bio = std::unique_ptr<BIO, Free<BIO, BIO_free_all>>;
using Cert = std::unique_ptr<X509, Free<X509, X509_free>>;
using Key = std::unique_ptr<EVP_PKEY, Free<EVP_PKEY, EVP_PKEY_free>>;
using Store = std::unique_ptr<X509_STORE, Free<X509_STORE, X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Free<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Free<PKCS7, PKCS7_free>>;

[[noreturn]] void fail(const SecurityFolder& f, const std::string& file, const std::string& what) {
  ERR_clear_error();
  throw environment_error("dds security: " + f.path(file) + ": " + what);
}

std::string openssl_reason() {
  const unsigned long e = ERR_peek_last_error();
  ERR_clear_error();
  if (e == 0) return "";
  const char* r = ERR_reason_error_string(e);
  return r ? std::string(" (") + r + ")" : std::string();
}

Bio open_file(const SecurityFolder& f, const std::string& file) {
  const std::string p = f.path(file);
  std::error_code ec;
  if (!fs::exists(p, ec)) fail(f, file, "missing (deploy/security/make-pki.sh writes it)");
  if (!fs::is_regular_file(p, ec)) fail(f, file, "not a regular file");
  Bio b(BIO_new_file(p.c_str(), "r"));
  if (!b) fail(f, file, "cannot be read" + openssl_reason());
  return b;
}

std::string asn1_time(const ASN1_TIME* t) {
  Bio b(BIO_new(BIO_s_mem()));
  ASN1_TIME_print(b.get(), t);
  char* data = nullptr;
  const long n = BIO_get_mem_data(b.get(), &data);
  return std::string(data, static_cast<std::size_t>(std::max(0L, n)));
}

Cert read_certificate(const SecurityFolder& f, const std::string& file) {
  Bio b = open_file(f, file);
  Cert c(PEM_read_bio_X509(b.get(), nullptr, nullptr, nullptr));
  if (!c) fail(f, file, "not a PEM certificate" + openssl_reason());
  // The built-in plugins know these two signature algorithms and refuse others.
  const int nid = X509_get_signature_nid(c.get());
  if (nid != NID_ecdsa_with_SHA256 && nid != NID_sha256WithRSAEncryption)
    fail(f, file,
         std::string("signed with ") + OBJ_nid2sn(nid) +
             "; DDS-Security takes ECDSA-SHA256 or RSA-SHA256 certificates only");
  if (X509_cmp_current_time(X509_get0_notBefore(c.get())) > 0)
    fail(f, file, "not valid before " + asn1_time(X509_get0_notBefore(c.get())) + " (check the clock)");
  if (X509_cmp_current_time(X509_get0_notAfter(c.get())) < 0)
    fail(f, file, "expired on " + asn1_time(X509_get0_notAfter(c.get())) + " (docs/security.md: rotation)");
  return c;
}

Store store_of(const X509* ca) {
  Store s(X509_STORE_new());
  X509_STORE_add_cert(s.get(), const_cast<X509*>(ca));
  return s;
}

std::string subject_of(const X509* c) {
  Bio b(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(b.get(), X509_get_subject_name(c), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(b.get(), &data);
  return std::string(data, static_cast<std::size_t>(std::max(0L, n)));
}

/// A distinguished name as its set of TYPE=value attributes: the plugins compare names so, in
/// any order ("CN=a,O=b" is "O=b, CN=a").
std::set<std::string> attributes(const std::string& name) {
  std::set<std::string> out;
  std::string cur;
  auto flush = [&] {
    const auto b = cur.find_first_not_of(" \t"), e = cur.find_last_not_of(" \t");
    if (b != std::string::npos) {
      std::string a = cur.substr(b, e - b + 1);
      const auto eq = a.find('=');
      std::string type = a.substr(0, eq);
      std::transform(type.begin(), type.end(), type.begin(), [](unsigned char ch) { return std::toupper(ch); });
      out.insert(type + (eq == std::string::npos ? "" : a.substr(eq)));
    }
    cur.clear();
  };
  for (std::size_t i = 0; i < name.size(); ++i) {
    if (name[i] == '\\' && i + 1 < name.size()) {
      cur += name[++i];
    } else if (name[i] == ',') {
      flush();
    } else {
      cur += name[i];
    }
  }
  flush();
  return out;
}

/// The signed document's text, verified against the permissions CA as the plugins do
/// (S/MIME, PKCS7_TEXT).
std::string verified_text(const SecurityFolder& f, const std::string& file, X509_STORE* permissions_ca) {
  Bio in = open_file(f, file);
  BIO* content = nullptr;
  Pkcs7 p7(SMIME_read_PKCS7(in.get(), &content));
  Bio content_owner(content);
  if (!p7) fail(f, file, "not an S/MIME signed document" + openssl_reason());
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, permissions_ca, content, out.get(), PKCS7_TEXT) != 1)
    fail(f, file, "its signature does not verify against " + f.permissions_ca + openssl_reason());
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(std::max(0L, n)));
}

std::string element(const std::string& xml, const std::string& tag) {
  const std::regex re("<" + tag + ">\\s*([^<]*?)\\s*</" + tag + ">");
  std::smatch m;
  return std::regex_search(xml, m, re) ? m[1].str() : std::string();
}

/// UTC seconds of a permissions validity time ("2026-12-17T16:03:59"); -1 when malformed.
std::int64_t utc_seconds(const std::string& t) {
  std::tm tm{};
  const char* end = strptime(t.c_str(), "%Y-%m-%dT%H:%M:%S", &tm);
  if (!end) return -1;
  return static_cast<std::int64_t>(timegm(&tm));
}

void check_grant(const SecurityFolder& f, const std::string& text) {
  const std::set<std::string> mine = attributes(f.subject);
  const std::regex grant_re("<grant[^>]*>([\\s\\S]*?)</grant>");
  std::vector<std::string> others;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), grant_re); it != std::sregex_iterator(); ++it) {
    const std::string body = (*it)[1].str();
    const std::string subject = element(body, "subject_name");
    if (attributes(subject) != mine) {
      others.push_back(subject);
      continue;
    }
    const std::int64_t now = static_cast<std::int64_t>(std::time(nullptr));
    const std::string nb = element(body, "not_before"), na = element(body, "not_after");
    const std::int64_t b = utc_seconds(nb), a = utc_seconds(na);
    if (b < 0 || a < 0) fail(f, f.permissions, "the grant for " + f.subject + " has no valid <validity>");
    if (now < b) fail(f, f.permissions, "the grant for " + f.subject + " is not valid before " + nb + " UTC");
    if (now > a) fail(f, f.permissions, "the grant for " + f.subject + " expired on " + na + " UTC");
    return;
  }
  std::string list;
  for (const std::string& o : others) list += (list.empty() ? "" : "; ") + o;
  fail(f, f.permissions,
       "has no grant for this participant's certificate, " + f.subject +
           (list.empty() ? std::string() : " (its grants are for " + list + ")"));
}

std::string absolute(const std::string& p) {
  std::error_code ec;
  const fs::path a = fs::absolute(p, ec);
  return ec ? p : a.lexically_normal().string();
}

}  // namespace

SecurityFolder check_security_folder(const std::string& dir) {
  SecurityFolder f;
  f.dir = absolute(dir);
  std::error_code ec;
  if (!fs::is_directory(f.dir, ec))
    throw environment_error("dds security: " + f.dir +
                            ": not a folder (deploy/security/make-pki.sh makes one per participant)");

  const Cert identity_ca = read_certificate(f, f.identity_ca);
  const Cert cert = read_certificate(f, f.certificate);
  {
    const Store s = store_of(identity_ca.get());
    StoreCtx ctx(X509_STORE_CTX_new());
    X509_STORE_CTX_init(ctx.get(), s.get(), cert.get(), nullptr);
    if (X509_verify_cert(ctx.get()) != 1)
      fail(f, f.certificate,
           std::string("not issued by ") + f.identity_ca + " (" +
               X509_verify_cert_error_string(X509_STORE_CTX_get_error(ctx.get())) + ")");
  }
  f.subject = subject_of(cert.get());
  {
    Bio b = open_file(f, f.private_key);
    const Key key(PEM_read_bio_PrivateKey(b.get(), nullptr, nullptr, nullptr));
    if (!key) fail(f, f.private_key, "not a PEM private key (or one protected by a passphrase)" + openssl_reason());
    if (X509_check_private_key(cert.get(), key.get()) != 1) fail(f, f.private_key, "not the key of " + f.certificate);
    const auto perms = fs::status(f.path(f.private_key), ec).permissions();
    if (!ec && (perms & (fs::perms::group_all | fs::perms::others_all)) != fs::perms::none)
      fail(f, f.private_key, "readable by others than its owner: chmod 600 it");
  }
  const Cert permissions_ca = read_certificate(f, f.permissions_ca);
  const Store s = store_of(permissions_ca.get());
  const std::string governance = verified_text(f, f.governance, s.get());
  if (governance.find("<domain_access_rules>") == std::string::npos)
    fail(f, f.governance, "signed, but not a DDS-Security governance document (no <domain_access_rules>)");
  const std::string permissions = verified_text(f, f.permissions, s.get());
  check_grant(f, permissions);
  return f;
}

namespace {

class SecurityListener final : public eprosima::fastdds::dds::DomainParticipantListener {
 public:
  void onParticipantAuthentication(eprosima::fastdds::dds::DomainParticipant*,
                                   eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) return;
    std::ostringstream guid;
    guid << info.guid.guidPrefix;
    std::lock_guard<std::mutex> lock(mutex_);
    ++refused_;
    // A refused peer retries its handshake: say it once.
    if (!told_.insert(guid.str()).second) return;
    std::fprintf(stderr,
                 "sprayplan: warning: dds security: refused participant %s: it failed authentication (no "
                 "certificate, or one this cell's identity CA did not issue)\n",
                 guid.str().c_str());
    std::fflush(stderr);
  }
  long refused() {
    std::lock_guard<std::mutex> lock(mutex_);
    return refused_;
  }

 private:
  std::mutex mutex_;
  std::set<std::string> told_;
  long refused_ = 0;
};

SecurityListener& listener() {
  static SecurityListener* l = new SecurityListener();  // never destroyed: participants may outlive statics
  return *l;
}

}  // namespace

eprosima::fastdds::dds::DomainParticipantListener* security_listener() { return &listener(); }
long refused_participants() { return listener().refused(); }

void add_security(const SecurityFolder& f, eprosima::fastdds::dds::DomainParticipantQos& qos) {
  auto& p = qos.properties().properties();
  auto uri = [&](const std::string& file) { return "file://" + f.path(file); };
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", uri(f.identity_ca));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", uri(f.certificate));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", uri(f.private_key));
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", uri(f.permissions_ca));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", uri(f.governance));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", uri(f.permissions));
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace sprayplan::dist
