#include "loop/loop_map.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <utility>

#include "datasets/input_error.h"

namespace vins::loop {
namespace {

constexpr char kMagic[] = "vins-drt map\n";
constexpr std::size_t kMagicBytes = sizeof(kMagic) - 1;
/// More corners than any keyframe keeps (orb_features is at most 5000, plus its tracked
/// points): a count beyond it is a damaged file, not an allocation to attempt.
constexpr std::uint32_t kMaxCorners = 100000;

/// FNV-1a, 64 bits: the map's checksum.
std::uint64_t fnv1a64(const char* p, std::size_t n) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(p[i]);
    h *= 0x100000001b3ULL;
  }
  return h;
}

void put_u64(std::string* out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_u32(std::string* out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_f64(std::string* out, double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  put_u64(out, bits);
}
void put_pose(std::string* out, const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  for (const double v :
       {T.translation().x(), T.translation().y(), T.translation().z(), q.x(), q.y(), q.z(), q.w()})
    put_f64(out, v);
}

/// The bytes of a map file and where reading is; errors name the file and the keyframe.
class Reader {
 public:
  Reader(std::string path, std::string bytes) : path_(std::move(path)), bytes_(std::move(bytes)) {}

  [[noreturn]] void fail(datasets::InputErrorKind kind, const std::string& message) const {
    const std::string where =
        keyframe_ < 0 ? std::string() : "keyframe " + std::to_string(keyframe_) + ": ";
    throw datasets::InputError(kind, path_, 0, where + message);
  }
  void at_keyframe(long long k) { keyframe_ = k; }

  const char* take(std::size_t n) {
    if (end() - pos_ < n)
      fail(datasets::InputErrorKind::kMalformedRow, "truncated (the file ends inside it)");
    const char* p = bytes_.data() + pos_;
    pos_ += n;
    return p;
  }
  std::uint64_t u64() {
    const auto* p = reinterpret_cast<const unsigned char*>(take(8));
    std::uint64_t v = 0;
    for (int i = 7; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  }
  std::uint32_t u32() {
    const auto* p = reinterpret_cast<const unsigned char*>(take(4));
    std::uint32_t v = 0;
    for (int i = 3; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  }
  double f64() {
    const std::uint64_t bits = u64();
    double v = 0.0;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  Eigen::Isometry3d pose(const char* what) {
    double v[7];
    for (double& x : v) x = f64();
    for (const double x : v)
      if (!std::isfinite(x))
        fail(datasets::InputErrorKind::kNonFinite, std::string(what) + " is not finite");
    const Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
    if (std::abs(q.norm() - 1.0) > 1e-6)
      fail(datasets::InputErrorKind::kMalformedRow,
           std::string(what) + " has a rotation quaternion of norm " + std::to_string(q.norm()));
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    return T;
  }
  std::size_t left() const { return end() - pos_; }
  /// The checksum at the end is right: from then on it is not data.
  bool sealed() {
    if (bytes_.size() < pos_ + 8) return false;
    const std::size_t body = bytes_.size() - 8;
    const auto* p = reinterpret_cast<const unsigned char*>(bytes_.data() + body);
    std::uint64_t stored = 0;
    for (int i = 7; i >= 0; --i) stored = (stored << 8) | p[i];
    if (stored != fnv1a64(bytes_.data(), body)) return false;
    end_ = body;
    return true;
  }

 private:
  std::string path_;
  std::string bytes_;
  std::size_t pos_ = 0;
  std::size_t end_ = std::string::npos;  ///< the data's end (before the checksum once sealed)
  long long keyframe_ = -1;
  std::size_t end() const { return std::min(end_, bytes_.size()); }
};

}  // namespace

void write_map(const std::string& path, const std::vector<MapKeyframe>& keyframes) {
  std::string out(kMagic, kMagicBytes);
  put_u32(&out, kMapVersion);
  put_u64(&out, keyframes.size());
  for (const MapKeyframe& k : keyframes) {
    put_u64(&out, static_cast<std::uint64_t>(k.t_ns));
    put_pose(&out, k.T_w_b);
    put_pose(&out, k.T_b_c);
    put_u32(&out, static_cast<std::uint32_t>(k.xy.size()));
    for (std::size_t c = 0; c < k.xy.size(); ++c) {
      put_f64(&out, k.xy[c].x());
      put_f64(&out, k.xy[c].y());
      out.append(
          reinterpret_cast<const char*>(k.descriptors.ptr<unsigned char>(static_cast<int>(c))), 32);
    }
  }
  put_u64(&out, fnv1a64(out.data(), out.size()));
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  file.write(out.data(), static_cast<std::streamsize>(out.size()));
  file.close();
  if (!file) throw std::runtime_error(path + ": cannot write");
}

std::vector<MapKeyframe> read_map(const std::string& path) {
  using datasets::InputErrorKind;
  if (!std::filesystem::exists(path))
    throw datasets::InputError(InputErrorKind::kMissingPath, path, 0, "file does not exist");
  if (!std::filesystem::is_regular_file(path))
    throw datasets::InputError(InputErrorKind::kMissingPath, path, 0, "not a file");
  std::ifstream file(path, std::ios::binary);
  if (!file) throw datasets::InputError(InputErrorKind::kMissingPath, path, 0, "cannot read");
  Reader r(path, std::string(std::istreambuf_iterator<char>(file), {}));
  if (r.left() < kMagicBytes || std::memcmp(r.take(kMagicBytes), kMagic, kMagicBytes) != 0)
    r.fail(InputErrorKind::kMalformedRow, "not a vins-drt map (vins run --save-map writes them)");
  const std::uint32_t version = r.u32();
  if (version != kMapVersion)
    r.fail(InputErrorKind::kMalformedRow, "map version " + std::to_string(version) +
                                              ", this build reads version " +
                                              std::to_string(kMapVersion));
  if (!r.sealed())
    r.fail(InputErrorKind::kMalformedRow,
           "its checksum does not match its content (a truncated or altered file)");
  const std::uint64_t count = r.u64();
  std::vector<MapKeyframe> out;
  for (std::uint64_t k = 0; k < count; ++k) {
    r.at_keyframe(static_cast<long long>(k));
    MapKeyframe kf;
    kf.t_ns = static_cast<std::int64_t>(r.u64());
    kf.T_w_b = r.pose("T_w_b");
    kf.T_b_c = r.pose("T_b_c");
    const std::uint32_t corners = r.u32();
    if (corners > kMaxCorners)
      r.fail(InputErrorKind::kMalformedRow, std::to_string(corners) + " corners, more than " +
                                                std::to_string(kMaxCorners) + " (a damaged file)");
    kf.descriptors = cv::Mat(static_cast<int>(corners), 32, CV_8UC1);
    for (std::uint32_t c = 0; c < corners; ++c) {
      const double x = r.f64();
      const double y = r.f64();
      if (!std::isfinite(x) || !std::isfinite(y))
        r.fail(InputErrorKind::kNonFinite, "corner " + std::to_string(c) + " is not finite");
      kf.xy.emplace_back(x, y);
      std::memcpy(kf.descriptors.ptr<unsigned char>(static_cast<int>(c)), r.take(32), 32);
    }
    out.push_back(std::move(kf));
  }
  r.at_keyframe(-1);
  if (r.left() > 0)
    r.fail(InputErrorKind::kMalformedRow,
           std::to_string(r.left()) + " bytes after the last keyframe (a damaged file)");
  return out;
}

}  // namespace vins::loop
