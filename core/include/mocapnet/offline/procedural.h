// Procedural motion on the canonical armature, for tests and demos that must
// run without the CMU files: a walking-in-place cycle (thighs and shins,
// counter-swinging arms with bent elbows, a little torso twist), root at the
// origin. Not training data.
#pragma once

#include "mocapnet/bvh.h"
#include "mocapnet/offline/dataset.h"

namespace mocapnet {

// `frames` frames at `fps`, one stride every `cycle_seconds`; channels in
// canonical units (degrees, mm), frame time 1/fps.
Motion ProceduralWalk(int frames, double fps = 30.0, double cycle_seconds = 1.2);

// The same cycle walking forward on a floor: each frame's root is moved so
// that the foot whose sole is lower (the stance foot) does not move
// horizontally and the lower sole touches Y = 0 (sole: the lower of ankle
// and toe end site, as floor.h), then the whole walk is turned by
// `heading_degrees` about the vertical. Starts with the root above the origin.
Motion GroundedWalk(int frames, double fps = 30.0, double heading_degrees = 0.0);

// The same walk as a one-clip pose library for the sample generator.
PoseLibrary ProceduralWalkLibrary(int frames);

}  // namespace mocapnet
