#include "loop/vocabulary.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <stdexcept>

namespace vins::loop {
namespace {

constexpr int kDescriptorBytes = 32;

/// xorshift32: a generator whose sequence is fixed by its seed on every platform (the standard
/// distributions are not).
std::uint32_t next_random(std::uint32_t* state) {
  std::uint32_t x = *state;
  x ^= x << 13;
  x ^= x >> 17;
  x ^= x << 5;
  *state = x;
  return x;
}

/// Uniform in [0, 1).
double next_unit(std::uint32_t* state) { return next_random(state) / 4294967296.0; }

/// Set bits of a word, by the SWAR sums (without a POPCNT instruction in the build, the
/// compiler's popcount is a library call, several times slower).
int popcount64(std::uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ULL);
  x = (x & 0x3333333333333333ULL) + ((x >> 2) & 0x3333333333333333ULL);
  x = (x + (x >> 4)) & 0x0f0f0f0f0f0f0f0fULL;
  return static_cast<int>((x * 0x0101010101010101ULL) >> 56);
}

/// Per byte value: its 8 bits, bit i in the low bit of byte i.
constexpr std::array<std::uint64_t, 256> make_spread_table() {
  std::array<std::uint64_t, 256> table{};
  for (std::uint64_t v = 0; v < 256; ++v)
    for (int i = 0; i < 8; ++i) table[v] |= ((v >> i) & 1u) << (8 * i);
  return table;
}
constexpr std::array<std::uint64_t, 256> kSpreadByte = make_spread_table();

int hamming_words(const std::array<std::uint64_t, 4>& a, const std::array<std::uint64_t, 4>& b) {
  return popcount64(a[0] ^ b[0]) + popcount64(a[1] ^ b[1]) + popcount64(a[2] ^ b[2]) +
         popcount64(a[3] ^ b[3]);
}

std::array<std::uint64_t, 4> load(const unsigned char* p) {
  std::array<std::uint64_t, 4> out{};
  std::memcpy(out.data(), p, kDescriptorBytes);
  return out;
}

void check_matrix(const cv::Mat& m) {
  if (m.empty()) return;
  if (m.type() != CV_8UC1 || m.cols != kDescriptorBytes)
    throw std::invalid_argument("Vocabulary: descriptors must be CV_8UC1 with 32 columns");
}

}  // namespace

int hamming256(const unsigned char* a, const unsigned char* b) {
  return hamming_words(load(a), load(b));
}

Vocabulary Vocabulary::train(const std::vector<cv::Mat>& images, const VocabularyOptions& options) {
  if (options.branching < 2 || options.depth < 1 || options.iterations < 1)
    throw std::invalid_argument("Vocabulary: branching >= 2, depth >= 1, iterations >= 1");
  std::vector<Descriptor> data;
  for (const cv::Mat& m : images) {
    check_matrix(m);
    for (int r = 0; r < m.rows; ++r) data.push_back(load(m.ptr<unsigned char>(r)));
  }
  if (data.empty()) throw std::invalid_argument("Vocabulary: no descriptors to train on");

  Vocabulary v;
  v.nodes_.emplace_back();
  std::vector<int> all(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) all[i] = static_cast<int>(i);
  std::uint32_t rng = options.seed == 0 ? 0x9e3779b9u : options.seed;
  v.split(0, data, all, 0, options, &rng);

  // IDF: how rare each word is among the training images.
  std::vector<int> images_with(static_cast<std::size_t>(v.words()), 0);
  int n_images = 0;
  for (const cv::Mat& m : images) {
    if (m.empty()) continue;
    ++n_images;
    std::set<int> seen;
    for (int r = 0; r < m.rows; ++r) seen.insert(v.word(m.ptr<unsigned char>(r)));
    for (const int w : seen) ++images_with[static_cast<std::size_t>(w)];
  }
  for (std::size_t w = 0; w < v.idf_.size(); ++w)
    v.idf_[w] = images_with[w] > 0 ? std::log(static_cast<double>(n_images) / images_with[w]) : 0.0;
  return v;
}

void Vocabulary::split(int node, const std::vector<Descriptor>& data, const std::vector<int>& idx,
                       int level, const VocabularyOptions& options, std::uint32_t* rng_state) {
  const auto make_leaf = [&] {
    nodes_[static_cast<std::size_t>(node)].word = static_cast<int>(idf_.size());
    idf_.push_back(0.0);
  };
  const int k = options.branching;
  if (level == options.depth || static_cast<int>(idx.size()) <= k) {
    make_leaf();
    return;
  }
  // k-means++ seeding on the Hamming distance.
  std::vector<Descriptor> centres;
  centres.push_back(data[static_cast<std::size_t>(idx[next_random(rng_state) % idx.size()])]);
  std::vector<double> nearest(idx.size(), 1e9);
  while (static_cast<int>(centres.size()) < k) {
    double total = 0.0;
    for (std::size_t i = 0; i < idx.size(); ++i) {
      const double d = hamming_words(data[static_cast<std::size_t>(idx[i])], centres.back());
      nearest[i] = std::min(nearest[i], d * d);
      total += nearest[i];
    }
    if (total <= 0.0) break;  // every descriptor equals a centre
    const double u = next_unit(rng_state) * total;
    double sum = 0.0;
    std::size_t pick = idx.size() - 1;
    for (std::size_t i = 0; i < idx.size(); ++i) {
      sum += nearest[i];
      if (sum > u) {
        pick = i;
        break;
      }
    }
    centres.push_back(data[static_cast<std::size_t>(idx[pick])]);
  }
  if (centres.size() < 2) {
    make_leaf();
    return;
  }
  // k-medians: assign to the nearest centre, move each centre to its members' bitwise majority.
  std::vector<int> assignment(idx.size(), -1);
  for (int it = 0; it < options.iterations; ++it) {
    bool changed = false;
    for (std::size_t i = 0; i < idx.size(); ++i) {
      int best = 0, best_d = 257;
      for (std::size_t c = 0; c < centres.size(); ++c) {
        const int d = hamming_words(data[static_cast<std::size_t>(idx[i])], centres[c]);
        if (d < best_d) {
          best_d = d;
          best = static_cast<int>(c);
        }
      }
      if (assignment[i] != best) {
        assignment[i] = best;
        changed = true;
      }
    }
    if (!changed) break;
    // One pass over the members: per centre, how many have each bit set. Each descriptor byte
    // adds its 8 bits at once into 8 byte-wide lanes (kSpreadByte), flushed before they can
    // overflow.
    std::vector<std::array<int, 256>> ones(centres.size());
    std::vector<std::array<std::uint64_t, 32>> lanes(centres.size());
    std::vector<int> count(centres.size(), 0);
    for (auto& o : ones) o.fill(0);
    for (auto& l : lanes) l.fill(0);
    const auto flush = [&](std::size_t c) {
      for (int byte = 0; byte < 32; ++byte) {
        for (int bit = 0; bit < 8; ++bit)
          ones[c][static_cast<std::size_t>(8 * byte + bit)] +=
              static_cast<int>((lanes[c][static_cast<std::size_t>(byte)] >> (8 * bit)) & 0xff);
        lanes[c][static_cast<std::size_t>(byte)] = 0;
      }
    };
    for (std::size_t i = 0; i < idx.size(); ++i) {
      const auto c = static_cast<std::size_t>(assignment[i]);
      const Descriptor& d = data[static_cast<std::size_t>(idx[i])];
      for (int w = 0; w < 4; ++w)
        for (int b = 0; b < 8; ++b)
          lanes[c][static_cast<std::size_t>(8 * w + b)] +=
              kSpreadByte[(d[static_cast<std::size_t>(w)] >> (8 * b)) & 0xff];
      if (++count[c] % 255 == 0) flush(c);
    }
    for (std::size_t c = 0; c < centres.size(); ++c) flush(c);
    for (std::size_t c = 0; c < centres.size(); ++c) {
      if (count[c] == 0) continue;  // an empty cluster keeps its centre
      Descriptor centre{};
      for (int b = 0; b < 256; ++b)
        if (2 * ones[c][static_cast<std::size_t>(b)] > count[c])
          centre[static_cast<std::size_t>(b / 64)] |= std::uint64_t{1} << (b % 64);
      centres[c] = centre;
    }
  }
  std::vector<std::vector<int>> members(centres.size());
  for (std::size_t i = 0; i < idx.size(); ++i)
    members[static_cast<std::size_t>(assignment[i])].push_back(idx[i]);
  std::vector<int> children;
  for (std::size_t c = 0; c < centres.size(); ++c) {
    if (members[c].empty()) continue;
    Node child;
    child.centre = centres[c];
    nodes_.push_back(child);
    children.push_back(static_cast<int>(nodes_.size()) - 1);
  }
  nodes_[static_cast<std::size_t>(node)].children = children;
  std::size_t child = 0;
  for (std::size_t c = 0; c < centres.size(); ++c) {
    if (members[c].empty()) continue;
    split(children[child++], data, members[c], level + 1, options, rng_state);
  }
}

int Vocabulary::word(const unsigned char* descriptor) const {
  const Descriptor d = load(descriptor);
  int node = 0;
  while (!nodes_[static_cast<std::size_t>(node)].children.empty()) {
    int best = -1, best_d = 257;
    for (const int c : nodes_[static_cast<std::size_t>(node)].children) {
      const int dc = hamming_words(d, nodes_[static_cast<std::size_t>(c)].centre);
      if (dc < best_d) {
        best_d = dc;
        best = c;
      }
    }
    node = best;
  }
  return nodes_[static_cast<std::size_t>(node)].word;
}

BowVector Vocabulary::transform(const cv::Mat& descriptors) const {
  check_matrix(descriptors);
  std::map<int, int> counts;
  for (int r = 0; r < descriptors.rows; ++r) ++counts[word(descriptors.ptr<unsigned char>(r))];
  BowVector out;
  double sum = 0.0;
  for (const auto& [w, n] : counts) {
    const double weight = n * idf_[static_cast<std::size_t>(w)];
    if (weight <= 0.0) continue;
    out.emplace_back(w, weight);
    sum += weight;
  }
  for (auto& [w, weight] : out) weight /= sum;
  return out;
}

double Vocabulary::score(const BowVector& a, const BowVector& b) {
  double s = 0.0;
  auto i = a.begin();
  auto j = b.begin();
  while (i != a.end() && j != b.end()) {
    if (i->first < j->first) {
      ++i;
    } else if (j->first < i->first) {
      ++j;
    } else {
      s += std::min(i->second, j->second);
      ++i;
      ++j;
    }
  }
  return s;
}

int BowDatabase::add(BowVector v) {
  const int id = size();
  for (const auto& [w, weight] : v) {
    if (static_cast<std::size_t>(w) >= inverted_.size())
      inverted_.resize(static_cast<std::size_t>(w) + 1);
    inverted_[static_cast<std::size_t>(w)].emplace_back(id, weight);
  }
  entries_.push_back(std::move(v));
  return id;
}

std::vector<std::pair<int, double>> BowDatabase::scores(const BowVector& query) const {
  std::map<int, double> acc;
  for (const auto& [w, weight] : query) {
    if (static_cast<std::size_t>(w) >= inverted_.size()) continue;
    for (const auto& [id, other] : inverted_[static_cast<std::size_t>(w)])
      acc[id] += std::min(weight, other);
  }
  return {acc.begin(), acc.end()};
}

}  // namespace vins::loop
