#pragma once
// The official NIQE pristine model shipped with the sources (metrics/data/, with its copyright
// notice): NIQE needs no learned weights, so evaluations compute it without being asked, unlike
// LPIPS and ARNIQA, whose weights stay absent unless a user supplies them (SPEC section 7).

#include <optional>
#include <string>

namespace wsnerf {

// sha256 of the official modelparameters.mat (utlive/niqe), as results record it.
constexpr const char kBundledNiqeModelSha256[] =
    "fa2aa4d12dd9595c3fb6bf8b4e1a15c79d5d1469238d0901c88dead195be578d";

// Path of the shipped niqe_modelparameters.mat: $WSNERF_NIQE_MODEL when set (a relocated copy),
// else the source tree's metrics/data/ (its path is compiled in). nullopt when no such file
// exists. A file whose sha256 is not the official one is a FileError naming it (a truncated
// checkout or a Git LFS pointer must not silently change every NIQE number).
std::optional<std::string> BundledNiqeModelPath();

}  // namespace wsnerf
