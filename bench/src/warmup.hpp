// Untimed builds on both systems before the first scene is measured.
//
// A process's first few hundred milliseconds of builds run up to twice as
// slowly on these machines, in every stage alike, for Embree as for pathkd
// (the run of 02c4d7a: the bunny, measured first, gave pathkd's kd rebuild
// 14.4 ms in its main row and 9.6 ms in a later row of the same
// configuration, Embree LOW 5.98 ms before pathkd and 4.0 after). Later
// scenes are not affected (the first three rebuilds of every row took 1.01
// times the last five, median over the rows). Warming both systems up first
// measures the first scene as the others are.
#pragma once

#include <functional>
#include <span>
#include <string>

#include "embree_runner.hpp"
#include "pathkd/engine.hpp"

namespace pathkd::bench {

/// Rebuilds a generated mesh of about 200K triangles with Embree's builder
/// (`embree_config`) and with each of `configs` on pathkd, in turn, for about
/// `seconds` (nothing is recorded); `engine` may be null. Returns the builds run.
unsigned warm_up(EmbreeDevice& embree, const EmbreeConfig& embree_config, Engine* engine,
                 std::span<const BuildConfig> configs, double seconds,
                 const std::function<void(const std::string&)>& log);

}  // namespace pathkd::bench
