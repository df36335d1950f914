// Place recognition by appearance: a bag of binary words over 256-bit ORB descriptors, after
// Galvez-Lopez and Tardos, "Bags of Binary Words for Fast Place Recognition in Image
// Sequences" (T-RO 2012): a vocabulary tree of k-medians clusters (centres by bitwise majority),
// TF-IDF weights, L1-normalized image vectors and the L1 score
//   s(a, b) = 1 - |a - b|_1 / 2 = sum over shared words of min(a_w, b_w)     (in [0, 1]).
// The vocabulary is trained on the run's own first keyframes (no file ships with vins-drt), so
// its words are the textures of the place being mapped; the training is deterministic.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace vins::loop {

/// An image as words: (word, weight) sorted by word, weights summing to 1.
using BowVector = std::vector<std::pair<int, double>>;

/// Hamming distance of two 32-byte descriptors.
int hamming256(const unsigned char* a, const unsigned char* b);

struct VocabularyOptions {
  int branching = 10;  ///< children per node
  int depth = 3;       ///< levels below the root: at most branching^depth words
  int iterations = 8;  ///< k-medians iterations per node
  std::uint32_t seed = 1;
};

class Vocabulary {
 public:
  /// Trains on the descriptors of a set of images (each a CV_8U matrix of 32 columns, one row
  /// per descriptor; empty ones are skipped). Throws std::invalid_argument for a matrix of
  /// another type or width, or when there are no descriptors at all.
  static Vocabulary train(const std::vector<cv::Mat>& images, const VocabularyOptions& options);

  int words() const { return static_cast<int>(idf_.size()); }

  /// The word (leaf) of one descriptor: the nearest child at each level.
  int word(const unsigned char* descriptor) const;

  /// An image's vector: term frequency times the word's IDF, L1-normalized (empty without
  /// descriptors or when every word's IDF is 0).
  BowVector transform(const cv::Mat& descriptors) const;

  /// The L1 score of two vectors, in [0, 1] (1: the same words in the same proportions).
  static double score(const BowVector& a, const BowVector& b);

 private:
  using Descriptor = std::array<std::uint64_t, 4>;
  struct Node {
    Descriptor centre{};
    std::vector<int> children;  ///< indices into nodes_; empty for a leaf
    int word = -1;              ///< a leaf's word
  };
  /// Clusters the descriptors idx of data into node's children, recursively to the depth.
  void split(int node, const std::vector<Descriptor>& data, const std::vector<int>& idx, int level,
             const VocabularyOptions& options, std::uint32_t* rng_state);

  std::vector<Node> nodes_;
  std::vector<double> idf_;  ///< per word: log(images / images containing it)
};

/// An inverted index of image vectors: which entries share words with a query, and their score.
class BowDatabase {
 public:
  /// Adds an image vector; returns its entry id (0, 1, ... in order of addition).
  int add(BowVector v);

  int size() const { return static_cast<int>(entries_.size()); }
  const BowVector& entry(int id) const { return entries_.at(static_cast<std::size_t>(id)); }

  /// The score of the query against every entry that shares a word with it, as (entry, score)
  /// in order of entry.
  std::vector<std::pair<int, double>> scores(const BowVector& query) const;

 private:
  std::vector<BowVector> entries_;
  std::vector<std::vector<std::pair<int, double>>> inverted_;  ///< word -> (entry, weight)
};

}  // namespace vins::loop
