#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>
#include <random>
#include <vector>

#include "core/camera_model.hpp"
#include "core/median_filter.hpp"

namespace sightline::core {
namespace {

// Random image with about `nan_fraction` invalid pixels; intensity when asked.
RangeImage RandomImage(int w, int h, double nan_fraction, bool with_intensity,
                       std::mt19937_64& rng) {
  std::uniform_real_distribution<float> range(0.5f, 3.0f), intensity(10.0f, 400.0f);
  std::bernoulli_distribution invalid(nan_fraction);
  RangeImage image(w, h, with_intensity);
  for (int i = 0; i < w * h; ++i) {
    image.range_m[i] = invalid(rng) ? kInvalidRange : range(rng);
    if (with_intensity) image.intensity[i] = intensity(rng);
  }
  return image;
}

// Textbook median of a sorted copy; even counts average the two middle values.
float OracleMedian(std::vector<float> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : (values[n / 2 - 1] + values[n / 2]) * 0.5f;
}

// Brute force over the explicit window definition: `frames` newest last, all same shape.
RangeImage OracleFilter(const std::deque<RangeImage>& frames, const MedianConfig& config) {
  const RangeImage& newest = frames.back();
  const int w = newest.width, h = newest.height;
  RangeImage out(w, h, newest.HasIntensity());
  const int first = std::max(0, static_cast<int>(frames.size()) - config.size_t);
  for (int v = 0; v < h; ++v) {
    for (int u = 0; u < w; ++u) {
      if (newest.HasIntensity())
        out.intensity[newest.Index(u, v)] = newest.intensity[newest.Index(u, v)];
      if (config.require_valid_centre && !newest.IsValid(u, v)) continue;
      std::vector<float> ranges, intensities;
      int window = 0;
      for (int k = first; k < static_cast<int>(frames.size()); ++k) {
        for (int dy = -config.size_y / 2; dy <= config.size_y / 2; ++dy) {
          for (int dx = -config.size_x / 2; dx <= config.size_x / 2; ++dx) {
            const int x = u + dx, y = v + dy;
            if (x < 0 || y < 0 || x >= w || y >= h) continue;
            ++window;
            if (!frames[k].IsValid(x, y)) continue;
            ranges.push_back(frames[k].Range(x, y));
            if (newest.HasIntensity())
              intensities.push_back(frames[k].intensity[frames[k].Index(x, y)]);
          }
        }
      }
      if (ranges.empty() || ranges.size() < config.min_valid_fraction * window) continue;
      out.range_m[out.Index(u, v)] = OracleMedian(ranges);
      if (newest.HasIntensity()) out.intensity[out.Index(u, v)] = OracleMedian(intensities);
    }
  }
  return out;
}

// Bitwise equality with NaN == NaN: the filter and the oracle do the same float operations.
void ExpectSameImage(const RangeImage& a, const RangeImage& b) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  ASSERT_EQ(a.HasIntensity(), b.HasIntensity());
  for (size_t i = 0; i < a.range_m.size(); ++i) {
    if (std::isnan(a.range_m[i]) || std::isnan(b.range_m[i])) {
      EXPECT_EQ(std::isnan(a.range_m[i]), std::isnan(b.range_m[i])) << "pixel " << i;
    } else {
      EXPECT_EQ(a.range_m[i], b.range_m[i]) << "pixel " << i;
    }
    if (a.HasIntensity()) {
      EXPECT_EQ(a.intensity[i], b.intensity[i]) << "intensity pixel " << i;
    }
  }
}

MedianConfig Sizes(int x, int y, int t) {
  MedianConfig config;
  config.size_x = x;
  config.size_y = y;
  config.size_t = t;
  return config;
}

TEST(MedianFilter, MatchesBruteForceOracleForSeveralSizes) {
  std::mt19937_64 rng(/*seed=*/42);
  for (const MedianConfig& config : {Sizes(1, 1, 1), Sizes(3, 3, 1), Sizes(1, 1, 3), Sizes(3, 3, 3),
                                     Sizes(5, 5, 1), Sizes(5, 3, 3), Sizes(1, 3, 5)}) {
    for (double nan_fraction : {0.0, 0.2, 0.6}) {
      SCOPED_TRACE(testing::Message() << config.size_x << "x" << config.size_y << "x"
                                      << config.size_t << " nan " << nan_fraction);
      SpatioTemporalMedianFilter filter(config);
      std::deque<RangeImage> history;
      for (int frame = 0; frame < 7; ++frame) {
        history.push_back(RandomImage(9, 7, nan_fraction, /*with_intensity=*/true, rng));
        ExpectSameImage(filter.Push(history.back()), OracleFilter(history, config));
      }
    }
  }
}

TEST(MedianFilter, OneByOneByOneIsIdentity) {
  std::mt19937_64 rng(/*seed=*/1);
  SpatioTemporalMedianFilter filter(Sizes(1, 1, 1));
  for (int frame = 0; frame < 3; ++frame) {
    RangeImage image = RandomImage(8, 6, 0.3, /*with_intensity=*/true, rng);
    image.t_capture_ns = 1000 * frame;
    const RangeImage out = filter.Push(image);
    ExpectSameImage(out, image);
    EXPECT_EQ(out.t_capture_ns, image.t_capture_ns);
  }
}

TEST(MedianFilter, SingleOutlierIsRemovedBy3x3) {
  RangeImage plane(7, 7);
  std::fill(plane.range_m.begin(), plane.range_m.end(), 1.0f);
  plane.range_m[plane.Index(3, 3)] = 5.0f;  // a flying pixel
  const RangeImage out = SpatioTemporalMedianFilter(Sizes(3, 3, 1)).Push(plane);
  for (float r : out.range_m) EXPECT_EQ(r, 1.0f);  // 8 of 9 samples are exactly 1
}

TEST(MedianFilter, DoesNotGrowIntoHolesAndNeedsHalfTheWindowValid) {
  RangeImage image(5, 5);
  std::fill(image.range_m.begin(), image.range_m.end(), 2.0f);
  image.range_m[image.Index(2, 2)] = kInvalidRange;  // a hole: stays a hole
  const RangeImage out = SpatioTemporalMedianFilter(Sizes(3, 3, 1)).Push(image);
  EXPECT_TRUE(std::isnan(out.Range(2, 2)));
  EXPECT_EQ(out.Range(1, 1), 2.0f);

  // Centre valid but 5 of its 9 window samples invalid: 4 < 9/2, so invalid.
  RangeImage sparse(3, 3);
  for (int i : {0, 2, 4, 6}) sparse.range_m[i] = 1.0f;  // centre (index 4) and three corners
  EXPECT_TRUE(std::isnan(SpatioTemporalMedianFilter(Sizes(3, 3, 1)).Push(sparse).Range(1, 1)));
  sparse.range_m[8] = 1.0f;  // now 5 of 9: valid
  EXPECT_EQ(SpatioTemporalMedianFilter(Sizes(3, 3, 1)).Push(sparse).Range(1, 1), 1.0f);
}

RangeImage Constant(int w, int h, float range_m) {
  RangeImage image(w, h);
  std::fill(image.range_m.begin(), image.range_m.end(), range_m);
  return image;
}

TEST(MedianFilter, CausalHistoryUsesWhatItHasThenTheLastTFrames) {
  SpatioTemporalMedianFilter filter(Sizes(1, 1, 3));
  // Exact: medians of small integers (and their halves) are representable in float.
  EXPECT_EQ(filter.Push(Constant(2, 2, 1.0f)).Range(0, 0), 1.0f);   // {1}
  EXPECT_EQ(filter.Push(Constant(2, 2, 2.0f)).Range(0, 0), 1.5f);   // {1, 2}
  EXPECT_EQ(filter.Push(Constant(2, 2, 3.0f)).Range(0, 0), 2.0f);   // {1, 2, 3}
  EXPECT_EQ(filter.Push(Constant(2, 2, 10.0f)).Range(0, 0), 3.0f);  // {2, 3, 10}: 1 dropped
  EXPECT_EQ(filter.FramesHeld(), 3);
  filter.Reset();
  EXPECT_EQ(filter.FramesHeld(), 0);
  EXPECT_EQ(filter.Push(Constant(2, 2, 7.0f)).Range(0, 0), 7.0f);  // history forgotten
}

TEST(MedianFilter, FrameOfAnotherSizeResetsHistory) {
  SpatioTemporalMedianFilter filter(Sizes(1, 1, 3));
  filter.Push(Constant(4, 4, 1.0f));
  filter.Push(Constant(4, 4, 1.0f));
  const RangeImage other = filter.Push(Constant(5, 4, 9.0f));
  ASSERT_EQ(other.width, 5);
  EXPECT_EQ(other.Range(0, 0), 9.0f);  // only its own frame
  EXPECT_EQ(filter.FramesHeld(), 1);
  EXPECT_EQ(filter.Push(Constant(5, 4, 8.0f)).Range(0, 0), 8.5f);  // {9, 8}

  RangeImage with_intensity(5, 4, /*with_intensity=*/true);
  std::fill(with_intensity.range_m.begin(), with_intensity.range_m.end(), 3.0f);
  EXPECT_EQ(filter.Push(with_intensity).Range(0, 0), 3.0f);  // intensity appeared: reset too
}

TEST(MedianFilter, StackEqualsPushingEachFrame) {
  std::mt19937_64 rng(/*seed=*/3);
  std::vector<RangeImage> frames;
  for (int k = 0; k < 5; ++k) frames.push_back(RandomImage(6, 5, 0.2, true, rng));
  const MedianConfig config = Sizes(3, 3, 3);
  const std::vector<RangeImage> stack = MedianFilterStack(frames, config);
  ASSERT_EQ(stack.size(), frames.size());
  SpatioTemporalMedianFilter filter(config);
  for (size_t k = 0; k < frames.size(); ++k) ExpectSameImage(stack[k], filter.Push(frames[k]));
}

TEST(MedianFilter, ConfigValidationAndParsing) {
  EXPECT_EQ(MedianConfig{}.Validate(), "");
  EXPECT_NE(Sizes(2, 3, 1).Validate(), "");
  EXPECT_NE(Sizes(3, 3, 4).Validate(), "");
  EXPECT_NE(Sizes(3, 0, 1).Validate(), "");
  EXPECT_NE(Sizes(-1, 3, 1).Validate(), "");
  MedianConfig bad_fraction;
  bad_fraction.min_valid_fraction = 1.5;
  EXPECT_NE(bad_fraction.Validate(), "");

  const auto parsed = ParseMedianConfig("5x3X7");
  ASSERT_TRUE(parsed.has_value());
  EXPECT_EQ(parsed->size_x, 5);
  EXPECT_EQ(parsed->size_y, 3);
  EXPECT_EQ(parsed->size_t, 7);
  MedianConfig base;
  base.min_valid_fraction = 0.25;
  EXPECT_EQ(ParseMedianConfig("1x1x3", base)->min_valid_fraction, 0.25);  // rest kept
  EXPECT_NE(ParseMedianConfig("4x4x1")->Validate(), "");  // parses; Validate rejects even
  for (const char* bad :
       {"", "3", "3x3", "3x3x", "3x3x3x3", "3x-3x3", "3x3x0", "a x3x3", "3x3x3 ", "3*3*3", "x3x3"})
    EXPECT_FALSE(ParseMedianConfig(bad).has_value()) << bad;
}

// Paper Fig. 7: 100 captures of a static plane at about 60 cm; each filter lowers the per-pixel
// temporal standard deviation.
TEST(MedianFilter, ReducesTemporalNoiseOnStaticPlaneLikeFig7) {
  const CameraModel camera;  // 64x64 radial, as the DP200
  constexpr double kPlaneM = 0.60, kSigmaM = 0.005;
  constexpr int kFrames = 100;
  std::mt19937_64 rng(/*seed=*/7);
  std::normal_distribution<double> noise(0.0, kSigmaM);
  std::vector<RangeImage> frames;
  for (int k = 0; k < kFrames; ++k) {
    RangeImage image(camera.width, camera.height);
    for (int v = 0; v < camera.height; ++v)
      for (int u = 0; u < camera.width; ++u)
        image.range_m[image.Index(u, v)] =
            static_cast<float>(kPlaneM * camera.RayZ1(u, v).norm() + noise(rng));
    frames.push_back(std::move(image));
  }
  // Mean over interior pixels of the temporal std, over frames 2..99 for every configuration
  // (so the 3-frame filters are past their warm-up).
  auto mean_temporal_std_m = [&](const std::vector<RangeImage>& seq) {
    double sum = 0;
    int pixels = 0;
    for (int v = 1; v + 1 < camera.height; ++v) {
      for (int u = 1; u + 1 < camera.width; ++u) {
        double s = 0, s2 = 0;
        int n = 0;
        for (int k = 2; k < kFrames; ++k) {
          const double r = seq[k].Range(u, v);
          s += r;
          s2 += r * r;
          ++n;
        }
        const double mean = s / n;
        sum += std::sqrt((s2 - n * mean * mean) / (n - 1));
        ++pixels;
      }
    }
    return sum / pixels;
  };
  const double raw = mean_temporal_std_m(frames);
  const double t3 = mean_temporal_std_m(MedianFilterStack(frames, Sizes(1, 1, 3)));
  const double s3 = mean_temporal_std_m(MedianFilterStack(frames, Sizes(3, 3, 1)));
  const double st3 = mean_temporal_std_m(MedianFilterStack(frames, Sizes(3, 3, 3)));
  std::printf("Fig. 7 (plane 60 cm, sigma 5 mm, 100 frames), mean per-pixel temporal std:\n");
  std::printf("  raw    %.3f mm\n  1x1x3  %.3f mm\n  3x3x1  %.3f mm\n  3x3x3  %.3f mm\n", raw * 1e3,
              t3 * 1e3, s3 * 1e3, st3 * 1e3);
  // 98 frames x 3844 pixels: the mean std is known to well under 1 %.
  EXPECT_NEAR(raw, kSigmaM, 0.02 * kSigmaM);
  // Median of 3 iid Gaussians has std ~0.67 sigma, of 9 ~0.42 sigma, of 27 ~0.25 sigma; the
  // bounds leave room for the plane's radial-range slope inside a 3x3 window (up to ~4 mm per
  // pixel at the image edge) and for the sampling error of the means.
  EXPECT_LT(t3, 0.75 * raw);
  EXPECT_LT(s3, 0.50 * raw);
  EXPECT_LT(st3, 0.32 * raw);
  EXPECT_LT(st3, std::min(t3, s3));
}

}  // namespace
}  // namespace sightline::core
