// Tracker::Restore and its parts (core/tracker.hpp): a tracker continued from a stored state,
// exactly where the history allows, else from the two frames the state names.
#include <algorithm>
#include <utility>

#include "core/tracker.hpp"

namespace sightline::core {

namespace {

// Keyframe `index` of `snapshot`, or null (SnapshotFits checks that every one needed is there).
const TrackerMapSnapshot::Keyframe* SnapshotKeyframe(const TrackerMapSnapshot& snapshot,
                                                     int index) {
  for (const TrackerMapSnapshot::Keyframe& kf : snapshot.keyframes)
    if (kf.index == index) return &kf;
  return nullptr;
}

}  // namespace

bool Tracker::Restore(const TrackerMotionState& state, const RangeImage& reference,
                      const RangeImage& last, const TrackerHistory* history) {
  state_ = state;
  if (!camera_problem_.empty()) return false;  // Track() reports every frame untracked
  state_.last_capture_ns = last.t_capture_ns;
  std::vector<float> last_intensity;
  levels_last_ = std::make_shared<Pyramid>(pyramids_.Build(last, map_ ? &last_intensity : nullptr));
  reference_.reset();
  recent_keyframes_.clear();
  restored_from_snapshot_ = 0;
  if (map_) map_->Reset();
  if (!state.has_reference) return true;
  // Only the map and the recent keyframes need the frames before the stop.
  const bool needs_history = map_ || config_.recovery;
  if (needs_history && history && ReplayHistory(state, reference, *history)) return true;
  restored_from_snapshot_ = 0;  // a replay that failed after starting from it

  // Without a usable history: the map restarts from the two frames the state names.
  std::vector<float> reference_intensity;
  PyramidPtr reference_levels = state.reference_is_last
                                    ? levels_last_
                                    : std::make_shared<Pyramid>(pyramids_.Build(
                                          reference, map_ ? &reference_intensity : nullptr));
  if (state.reference_is_last) reference_intensity = last_intensity;
  RebuildFromTwoFrames(std::move(reference_levels), reference_intensity, *levels_last_,
                       !state.reference_is_last && state.last_tracked, state.T_world_reference,
                       state.T_world_last, state.reference_index);
  if (!needs_history) return true;
  // Noted in the state, so that a later restore rebuilds the same map from here.
  state_.rebuilt_at = state.frames;
  state_.rebuilt_reference_index = state.reference_index;
  state_.rebuilt_reference_is_last = state.reference_is_last;
  state_.rebuilt_last_tracked = state.last_tracked;
  state_.T_world_rebuilt_reference = state.T_world_reference;
  state_.T_world_rebuilt_last = state.T_world_last;
  return false;
}

void Tracker::RebuildFromTwoFrames(PyramidPtr reference_levels,
                                   const std::vector<float>& reference_intensity,
                                   const Pyramid& last_levels, bool fuse_last,
                                   const Eigen::Isometry3d& T_world_reference,
                                   const Eigen::Isometry3d& T_world_last, int reference_index) {
  recent_keyframes_.clear();
  reference_ = std::move(reference_levels);
  if (map_) {
    map_->Reset();  // no snapshots from a rebuilt map either (MapSnapshot)
    map_->Integrate(reference_->front().range_m, T_world_reference);
    if (fuse_last) map_->Integrate(last_levels.front().range_m, T_world_last);
    reference_ = RenderReference(reference_->front(), reference_intensity, T_world_reference);
  }
  pyramids_.MakeScene(*reference_);
  // Older keyframes: recovery restarts from the reference alone.
  if (config_.recovery)
    recent_keyframes_.push_back({reference_, T_world_reference, reference_index});
}

bool Tracker::ReplayRebuild(const TrackerMotionState& state, const TrackerHistory& history,
                            std::vector<Keyframe>* keyframes) {
  const int newest = state.rebuilt_at - 1;
  const bool is_last = state.rebuilt_reference_is_last;
  auto load = [&](int index, RangeImage* frame) {
    TrackedFrame ignored;  // the poses are the state's
    return (history.load_frame ? history.load_frame(index, frame)
                               : history.load(index, frame, &ignored)) &&
           frame->width == input_camera_.width && frame->height == input_camera_.height;
  };
  RangeImage reference, last;
  if (state.rebuilt_reference_index < 0 || state.rebuilt_reference_index > newest ||
      is_last != (state.rebuilt_reference_index == newest) || !load(newest, &last) ||
      (!is_last && !load(state.rebuilt_reference_index, &reference)))
    return false;
  std::vector<float> last_intensity, reference_intensity;
  const PyramidPtr last_levels =
      std::make_shared<Pyramid>(pyramids_.Build(last, map_ ? &last_intensity : nullptr));
  PyramidPtr reference_levels = is_last ? last_levels
                                        : std::make_shared<Pyramid>(pyramids_.Build(
                                              reference, map_ ? &reference_intensity : nullptr));
  if (is_last) reference_intensity = last_intensity;
  RebuildFromTwoFrames(std::move(reference_levels), reference_intensity, *last_levels,
                       !is_last && state.rebuilt_last_tracked, state.T_world_rebuilt_reference,
                       state.T_world_rebuilt_last, state.rebuilt_reference_index);
  keyframes->push_back(
      {reference_, state.T_world_rebuilt_reference, state.rebuilt_reference_index});
  reference_.reset();  // chosen among the keyframes, like any other
  return true;
}

bool Tracker::SnapshotFits(const TrackerMapSnapshot& snapshot, const TrackerMotionState& state,
                           const std::vector<int>& wanted) const {
  // Taken by this tracker's configuration on the way to `state`: no rebuild since, and every
  // keyframe the restore needs from before it, at the size this tracker renders.
  const CameraModel& finest = pyramids_.cameras().front();
  if (state.rebuilt_at != 0 || snapshot.frames <= 0 || snapshot.frames > state.frames) return false;
  for (const int index : wanted) {
    if (index >= snapshot.frames) break;
    const TrackerMapSnapshot::Keyframe* kf = SnapshotKeyframe(snapshot, index);
    if (!kf || kf->rendered.width != finest.width || kf->rendered.height != finest.height ||
        kf->rendered.range_m.size() != static_cast<size_t>(finest.PixelCount()) ||
        (!kf->rendered.intensity.empty() &&
         kf->rendered.intensity.size() != kf->rendered.range_m.size()))
      return false;
  }
  return true;
}

bool Tracker::ReplayHistory(const TrackerMotionState& state, const RangeImage& reference,
                            const TrackerHistory& history) {
  if (!history.load) return false;
  // The keyframes Track() would still hold: the newest (the reference, unless a fallback or a
  // recovery moved it) and, with recovery, the ones before it.
  const size_t keep = KeptKeyframes();
  // An earlier restore rebuilt the map from two frames at `start`: the frames before were never
  // fused into the map the tracker went on with, nor were their keyframes kept.
  const int start = state.rebuilt_at;
  if (start < 0 || start > state.frames) return false;
  std::vector<int> wanted;
  for (const int index : history.keyframes)
    if (index >= start && index < state.frames) wanted.push_back(index);
  if (wanted.empty() && start == 0) return false;
  if (wanted.size() > keep)
    wanted.erase(wanted.begin(), wanted.end() - static_cast<ptrdiff_t>(keep));

  std::vector<Keyframe> keyframes;
  RangeImage frame, scratch;
  TrackedFrame outcome;
  if (start > 0 && !ReplayRebuild(state, history, &keyframes)) return false;
  size_t next_wanted = 0;
  // With the map every frame is fused again, in order; without it only the keyframes are needed.
  int first = map_ ? start : wanted.empty() ? state.frames : wanted.front();
  if (const TrackerMapSnapshot* snapshot = history.snapshot;
      map_ && snapshot && SnapshotFits(*snapshot, state, wanted) && map_->SetState(snapshot->map)) {
    // The map after snapshot->frames frames, and the keyframes before it as rendered then.
    for (; next_wanted < wanted.size() && wanted[next_wanted] < snapshot->frames; ++next_wanted) {
      const TrackerMapSnapshot::Keyframe& kf = *SnapshotKeyframe(*snapshot, wanted[next_wanted]);
      keyframes.push_back({pyramids_.BuildScene(kf.rendered), kf.T_world_sensor, kf.index});
      map_->Remember(kf);
    }
    first = snapshot->frames;
    restored_from_snapshot_ = snapshot->frames;
  }
  for (int index = first; index < state.frames; ++index) {
    const bool is_wanted = next_wanted < wanted.size() && wanted[next_wanted] == index;
    if (!map_ && !is_wanted) continue;
    outcome = TrackedFrame{};
    if (!history.load(index, &frame, &outcome)) return false;
    if (frame.width != input_camera_.width || frame.height != input_camera_.height) return false;
    // A keyframe that was not tracked was re-anchored: the map and the keyframes restart there.
    const bool reanchored = outcome.keyframe && !outcome.tracked;
    if (is_wanted && !outcome.keyframe) return false;
    if (map_ && reanchored) map_->Reset();
    if (map_ && (outcome.tracked || reanchored))
      map_->Integrate(pyramids_.FinestImage(frame, &scratch).range_m, outcome.T_world_sensor);
    if (!is_wanted) continue;
    ++next_wanted;
    if (reanchored) keyframes.clear();
    std::vector<float> intensity;
    PyramidPtr scene = std::make_shared<Pyramid>(
        pyramids_.Build(frame, map_ ? &intensity : nullptr, /*as_scene=*/!map_));
    if (map_) scene = RenderReference(scene->front(), intensity, outcome.T_world_sensor, index);
    pyramids_.MakeScene(*scene);
    keyframes.push_back({scene, outcome.T_world_sensor, index});
  }
  if (next_wanted != wanted.size()) return false;
  if (keyframes.size() > keep)
    keyframes.erase(keyframes.begin(), keyframes.end() - static_cast<ptrdiff_t>(keep));
  // The reference is one of these keyframes (the newest, or an older one a recovery went back
  // to), or the raw frame before the one that fell back to it (not a keyframe: Track() aligned
  // to that frame's own pyramid, which `reference` is).
  for (auto kf = keyframes.rbegin(); kf != keyframes.rend(); ++kf)
    if (kf->index == state.reference_index &&
        kf->T_world_sensor.matrix() == state.T_world_reference.matrix()) {
      reference_ = kf->levels;
      break;
    }
  const bool reference_is_keyframe = std::find(history.keyframes.begin(), history.keyframes.end(),
                                               state.reference_index) != history.keyframes.end();
  if (!reference_ && !reference_is_keyframe && !state.reference_is_last &&
      state.reference_index >= 0 && state.reference_index < state.frames &&
      reference.width == input_camera_.width && reference.height == input_camera_.height) {
    reference_ = pyramids_.BuildScene(reference);
  }
  if (!reference_) return false;
  if (state.reference_is_last && keyframes.back().levels != reference_) return false;
  if (config_.recovery) recent_keyframes_ = std::move(keyframes);
  return true;
}

}  // namespace sightline::core
