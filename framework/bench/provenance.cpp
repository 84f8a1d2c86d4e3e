#include <receptune/bench/provenance.hpp>

#include <time.h>
#include <unistd.h>

#include <array>
#include <cstdint>
#include <cstdio>
#include <map>

#include <receptune/bench/records.hpp>
#include <receptune/error.hpp>

namespace receptune::bench {

std::string host_name() {
  char buf[256] = {0};
  if (::gethostname(buf, sizeof buf - 1) != 0 || buf[0] == '\0') return "unknown";
  return buf;
}

std::string sha256_hex(const std::string& data) {
  static const std::array<std::uint32_t, 64> k = {
      0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
      0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
      0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
      0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
      0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
      0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
      0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
      0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};
  std::array<std::uint32_t, 8> h = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                    0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::string m = data;
  const std::uint64_t bits = static_cast<std::uint64_t>(data.size()) * 8;
  m += static_cast<char>(0x80);
  while (m.size() % 64 != 56) m += '\0';
  for (int i = 7; i >= 0; --i) m += static_cast<char>((bits >> (8 * i)) & 0xff);
  auto rot = [](std::uint32_t x, int n) { return (x >> n) | (x << (32 - n)); };
  for (size_t off = 0; off < m.size(); off += 64) {
    std::uint32_t w[64];
    for (int i = 0; i < 16; ++i)
      w[i] = (static_cast<std::uint32_t>(static_cast<unsigned char>(m[off + 4 * i])) << 24) |
             (static_cast<std::uint32_t>(static_cast<unsigned char>(m[off + 4 * i + 1])) << 16) |
             (static_cast<std::uint32_t>(static_cast<unsigned char>(m[off + 4 * i + 2])) << 8) |
             static_cast<std::uint32_t>(static_cast<unsigned char>(m[off + 4 * i + 3]));
    for (int i = 16; i < 64; ++i) {
      const std::uint32_t s0 = rot(w[i - 15], 7) ^ rot(w[i - 15], 18) ^ (w[i - 15] >> 3);
      const std::uint32_t s1 = rot(w[i - 2], 17) ^ rot(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    std::array<std::uint32_t, 8> v = h;
    for (int i = 0; i < 64; ++i) {
      const std::uint32_t s1 = rot(v[4], 6) ^ rot(v[4], 11) ^ rot(v[4], 25);
      const std::uint32_t ch = (v[4] & v[5]) ^ (~v[4] & v[6]);
      const std::uint32_t t1 = v[7] + s1 + ch + k[static_cast<size_t>(i)] + w[i];
      const std::uint32_t s0 = rot(v[0], 2) ^ rot(v[0], 13) ^ rot(v[0], 22);
      const std::uint32_t maj = (v[0] & v[1]) ^ (v[0] & v[2]) ^ (v[1] & v[2]);
      const std::uint32_t t2 = s0 + maj;
      v = {t1 + t2, v[0], v[1], v[2], v[3] + t1, v[4], v[5], v[6]};
    }
    for (size_t i = 0; i < 8; ++i) h[i] += v[i];
  }
  char out[65];
  for (size_t i = 0; i < 8; ++i) std::snprintf(out + 8 * i, 9, "%08x", h[i]);
  return std::string(out, 64);
}

std::string first_difference(const nlohmann::json& a, const nlohmann::json& b, const std::string& path) {
  const std::string here = path.empty() ? "(record)" : path;
  if (a.is_object() && b.is_object()) {
    for (const auto& [k, v] : a.items()) {
      const std::string p = path.empty() ? k : path + "." + k;
      if (!b.contains(k)) return p + ": " + v.dump() + " vs (absent)";
      if (std::string d = first_difference(v, b.at(k), p); !d.empty()) return d;
    }
    for (const auto& [k, v] : b.items())
      if (!a.contains(k)) return (path.empty() ? k : path + "." + k) + ": (absent) vs " + v.dump();
    return "";
  }
  if (a.is_array() && b.is_array()) {
    for (size_t i = 0; i < a.size() && i < b.size(); ++i)
      if (std::string d = first_difference(a[i], b[i], path + "[" + std::to_string(i) + "]"); !d.empty()) return d;
    if (a.size() != b.size())
      return here + ": " + std::to_string(a.size()) + " entries vs " + std::to_string(b.size());
    return "";
  }
  if (a == b) return "";
  std::string x = a.dump(), y = b.dump();
  if (x.size() > 80) x = x.substr(0, 77) + "...";
  if (y.size() > 80) y = y.substr(0, 77) + "...";
  return here + ": " + x + " vs " + y;
}

namespace {

/// What must agree between every record summarised together.
nlohmann::json shared_part(const nlohmann::json& r) {
  nlohmann::json s = nlohmann::json::object();
  const nlohmann::json& c = r.at("config");
  for (const char* k : {"budget", "time_limit", "restarts"})
    s[k] = c.contains(k) ? c.at(k) : nlohmann::json(nullptr);
  s["receptune_version"] = r.value("receptune_version", "");
  s["git_commit"] = r.value("git_commit", "");
  return s;
}

nlohmann::json without_seed(const nlohmann::json& config) {
  nlohmann::json c = config;
  c.erase("seed");
  return c;
}

}  // namespace

void check_records_agree(const std::vector<nlohmann::json>& records, const std::vector<std::string>& origins) {
  auto where = [&](size_t i) { return i < origins.size() ? origins[i] : std::string("runs.jsonl"); };
  std::map<std::string, size_t> first_of_key, first_of_cell;
  for (size_t i = 0; i < records.size(); ++i) {
    const nlohmann::json& r = records[i];
    const std::string key = record_key(r);
    if (!r.contains("config") || !r["config"].is_object() || !r.contains("config_hash"))
      throw Error(where(i) + ": run " + key + " has no config and config_hash (written by an older receptune?); "
                  "it cannot be checked, rerun it");
    if (r["config_hash"] != sha256_hex(r["config"].dump()))
      throw Error(where(i) + ": run " + key + ": config_hash does not match its config (the record was edited)");
    if (auto [it, fresh] = first_of_key.emplace(key, i); !fresh)
      throw Error("run " + key + " is recorded twice (" + where(it->second) + " and " + where(i) +
                  "); merge only folders of disjoint runs");
    if (i > 0)
      if (const std::string d = first_difference(shared_part(records[0]), shared_part(r)); !d.empty())
        throw Error("records disagree: " + where(0) + " run " + record_key(records[0]) + " and " + where(i) + " run " +
                    key + " differ in " + d);
    const std::string cell = r.value("cell", "");
    auto [it, fresh] = first_of_cell.emplace(cell, i);
    if (!fresh)
      if (const std::string d = first_difference(without_seed(records[it->second]["config"]), without_seed(r["config"]));
          !d.empty())
        throw Error("records of cell " + cell + " disagree: " + where(it->second) + " run " +
                    record_key(records[it->second]) + " and " + where(i) + " run " + key + " differ in config." + d);
  }
}

}  // namespace receptune::bench
