// Procedural motion on the canonical armature, for tests and demos that must
// run without the CMU files: a walking-in-place cycle (thighs and shins,
// counter-swinging arms with bent elbows, a little torso twist), root at the
// origin. Not training data.
#pragma once

#include "mocapnet/bvh.h"

namespace mocapnet {

// `frames` frames at `fps`, one stride every `cycle_seconds`; channels in
// canonical units (degrees, mm), frame time 1/fps.
Motion ProceduralWalk(int frames, double fps = 30.0, double cycle_seconds = 1.2);

}  // namespace mocapnet
