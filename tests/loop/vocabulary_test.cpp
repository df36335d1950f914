// The bag of binary words of loop/vocabulary.h: the Hamming distance, the k-medians tree's
// words, TF-IDF vectors and their L1 score, the inverted index, and place recognition among
// synthetic places whose images draw their descriptors from place-specific textures.
#include "loop/vocabulary.h"

#include <algorithm>
#include <bitset>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <iostream>

namespace vins::loop {
namespace {

using Descriptor = std::vector<unsigned char>;

Descriptor random_descriptor(std::mt19937* rng) {
  Descriptor d(32);
  for (unsigned char& b : d) b = static_cast<unsigned char>((*rng)() & 0xff);
  return d;
}

/// d with each bit flipped with probability p.
Descriptor flipped(const Descriptor& d, double p, std::mt19937* rng) {
  Descriptor out = d;
  for (int bit = 0; bit < 256; ++bit)
    if (static_cast<double>((*rng)()) / 4294967296.0 < p)
      out[static_cast<std::size_t>(bit / 8)] ^= static_cast<unsigned char>(1u << (bit % 8));
  return out;
}

cv::Mat matrix_of(const std::vector<Descriptor>& rows) {
  cv::Mat m(static_cast<int>(rows.size()), 32, CV_8UC1);
  for (std::size_t r = 0; r < rows.size(); ++r)
    std::copy(rows[r].begin(), rows[r].end(), m.ptr<unsigned char>(static_cast<int>(r)));
  return m;
}

/// Places: each a set of corner textures (descriptor prototypes); an image of a place shows a
/// random 60 % of its textures, each seen with 8 % of its bits flipped, plus 20 % clutter.
struct Places {
  std::vector<std::vector<Descriptor>> textures;

  Places(int n, int textures_per_place, std::mt19937* rng) {
    for (int p = 0; p < n; ++p) {
      textures.emplace_back();
      for (int t = 0; t < textures_per_place; ++t)
        textures.back().push_back(random_descriptor(rng));
    }
  }

  cv::Mat image(int place, std::mt19937* rng) const {
    std::vector<Descriptor> rows;
    for (const Descriptor& t : textures[static_cast<std::size_t>(place)]) {
      if ((*rng)() % 10 < 6) rows.push_back(flipped(t, 0.08, rng));
      if ((*rng)() % 10 < 2) rows.push_back(random_descriptor(rng));
    }
    return matrix_of(rows);
  }

  /// n images, of the places in turn.
  std::vector<cv::Mat> images(int n, std::mt19937* rng) const {
    std::vector<cv::Mat> out;
    for (int i = 0; i < n; ++i) out.push_back(image(i % static_cast<int>(textures.size()), rng));
    return out;
  }
};

TEST(Vocabulary, HammingCountsDifferingBits) {
  std::mt19937 rng(3);
  const Descriptor a = random_descriptor(&rng);
  Descriptor b = a;
  EXPECT_EQ(hamming256(a.data(), b.data()), 0);
  b[0] ^= 0x81;
  b[31] ^= 0x10;
  EXPECT_EQ(hamming256(a.data(), b.data()), 3);
  Descriptor inverted = a;
  for (unsigned char& x : inverted) x = static_cast<unsigned char>(~x);
  EXPECT_EQ(hamming256(a.data(), inverted.data()), 256);
}

// Descriptors drawn around 40 prototypes: the tree gives the copies of one prototype the same
// word nearly always, and different prototypes different words.
TEST(Vocabulary, CopiesOfOneTextureShareAWord) {
  std::mt19937 rng(5);
  std::vector<Descriptor> prototypes;
  for (int k = 0; k < 40; ++k) prototypes.push_back(random_descriptor(&rng));
  std::vector<cv::Mat> images;
  for (int i = 0; i < 30; ++i) {
    std::vector<Descriptor> rows;
    for (const Descriptor& p : prototypes) rows.push_back(flipped(p, 0.05, &rng));
    images.push_back(matrix_of(rows));
  }
  const Vocabulary v = Vocabulary::train(images, VocabularyOptions{});
  EXPECT_GE(v.words(), 40);
  EXPECT_LE(v.words(), 1000);
  int same = 0, total = 0;
  std::vector<int> word_of_prototype;
  for (const Descriptor& p : prototypes) {
    const int w = v.word(p.data());
    word_of_prototype.push_back(w);
    for (int copy = 0; copy < 20; ++copy) {
      const Descriptor d = flipped(p, 0.05, &rng);
      same += v.word(d.data()) == w ? 1 : 0;
      ++total;
    }
  }
  // Measured: 0.99.
  EXPECT_GT(static_cast<double>(same) / total, 0.9);
  std::sort(word_of_prototype.begin(), word_of_prototype.end());
  EXPECT_EQ(
      std::unique(word_of_prototype.begin(), word_of_prototype.end()) - word_of_prototype.begin(),
      40);
}

TEST(Vocabulary, TrainingIsDeterministic) {
  std::mt19937 rng(7);
  const std::vector<cv::Mat> images = Places(10, 60, &rng).images(30, &rng);
  const Vocabulary a = Vocabulary::train(images, VocabularyOptions{});
  const Vocabulary b = Vocabulary::train(images, VocabularyOptions{});
  ASSERT_EQ(a.words(), b.words());
  for (const cv::Mat& m : images) EXPECT_EQ(a.transform(m), b.transform(m));
  VocabularyOptions other_seed;
  other_seed.seed = 2;
  const Vocabulary c = Vocabulary::train(images, other_seed);
  EXPECT_NE(a.transform(images[0]), c.transform(images[0]));
}

TEST(Vocabulary, VectorsAreNormalizedAndTheScoreIsTheirL1Overlap) {
  std::mt19937 rng(11);
  const std::vector<cv::Mat> images = Places(10, 60, &rng).images(30, &rng);
  const Vocabulary v = Vocabulary::train(images, VocabularyOptions{});
  const BowVector a = v.transform(images[0]);
  const BowVector b = v.transform(images[1]);
  double sum = 0.0;
  for (const auto& [w, weight] : a) {
    EXPECT_GT(weight, 0.0);
    sum += weight;
  }
  EXPECT_NEAR(sum, 1.0, 1e-12);
  ASSERT_TRUE(std::is_sorted(a.begin(), a.end()));
  EXPECT_NEAR(Vocabulary::score(a, a), 1.0, 1e-12);
  EXPECT_DOUBLE_EQ(Vocabulary::score(a, b), Vocabulary::score(b, a));
  // 1 - |a - b|_1 / 2, computed over the union of the words.
  std::map<int, double> diff;
  for (const auto& [w, x] : a) diff[w] += x;
  for (const auto& [w, x] : b) diff[w] -= x;
  double l1 = 0.0;
  for (const auto& [w, x] : diff) l1 += std::abs(x);
  EXPECT_NEAR(Vocabulary::score(a, b), 1.0 - 0.5 * l1, 1e-12);
  EXPECT_EQ(Vocabulary::score(a, BowVector{}), 0.0);
  EXPECT_TRUE(v.transform(cv::Mat()).empty());
}

// 20 places, the vocabulary trained on five images of each of the first 10: a new image of each
// of those scores highest against an earlier image of its own place, among all 20 (measured:
// own 0.16-0.28, the best other 0.10-0.15). The inverted index gives the same scores as the
// direct product. (Random textures the vocabulary never saw land in words by chance: the
// places 10-19 are recognized 2 times in 10. LoopCloser retrains as it goes.)
TEST(Vocabulary, AnImageScoresHighestAgainstItsOwnPlace) {
  std::mt19937 rng(13);
  const Places places(20, 80, &rng);
  std::vector<cv::Mat> training;
  for (int i = 0; i < 50; ++i) training.push_back(places.image(i % 10, &rng));
  const Vocabulary v = Vocabulary::train(training, VocabularyOptions{});
  BowDatabase db;
  std::vector<BowVector> entries;
  for (int p = 0; p < 20; ++p) {
    entries.push_back(v.transform(places.image(p, &rng)));
    EXPECT_EQ(db.add(entries.back()), p);
  }
  EXPECT_EQ(db.size(), 20);
  int right = 0, unseen_right = 0;
  double worst_margin = 1.0;
  for (int p = 0; p < 20; ++p) {
    const BowVector q = v.transform(places.image(p, &rng));
    const std::vector<std::pair<int, double>> scores = db.scores(q);
    double own = 0.0, best_other = 0.0;
    for (const auto& [entry, score] : scores) {
      EXPECT_NEAR(score, Vocabulary::score(q, db.entry(entry)), 1e-12);
      if (entry == p) {
        own = score;
      } else {
        best_other = std::max(best_other, score);
      }
    }
    if (p >= 10) {
      unseen_right += own > best_other ? 1 : 0;
      continue;
    }
    right += own > best_other ? 1 : 0;
    worst_margin = std::min(worst_margin, own - best_other);
  }
  EXPECT_EQ(right, 10) << "worst margin " << worst_margin;
  std::cout << "places the vocabulary never saw, recognized: " << unseen_right << " of 10\n";
  EXPECT_GT(worst_margin, 0.03);
}

TEST(Vocabulary, BadInputIsRefusedWithItsReason) {
  const auto message = [](const std::vector<cv::Mat>& images, const VocabularyOptions& o) {
    try {
      Vocabulary::train(images, o);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message({}, VocabularyOptions{}), "Vocabulary: no descriptors to train on");
  EXPECT_EQ(message({cv::Mat()}, VocabularyOptions{}), "Vocabulary: no descriptors to train on");
  EXPECT_EQ(message({cv::Mat(3, 16, CV_8UC1, cv::Scalar(0))}, VocabularyOptions{}),
            "Vocabulary: descriptors must be CV_8UC1 with 32 columns");
  EXPECT_EQ(message({cv::Mat(3, 32, CV_32FC1, cv::Scalar(0))}, VocabularyOptions{}),
            "Vocabulary: descriptors must be CV_8UC1 with 32 columns");
  VocabularyOptions one_branch;
  one_branch.branching = 1;
  EXPECT_EQ(message({cv::Mat(3, 32, CV_8UC1, cv::Scalar(0))}, one_branch),
            "Vocabulary: branching >= 2, depth >= 1, iterations >= 1");
  // Identical descriptors: one word, and the tree still gives it.
  const Vocabulary v = Vocabulary::train({cv::Mat(30, 32, CV_8UC1, cv::Scalar(7))}, {});
  EXPECT_EQ(v.words(), 1);
}

}  // namespace
}  // namespace vins::loop
