#pragma once
// Hooks of the methods that train towards 2D deblurred estimates (SPEC 6): `deepdeblurrf` and
// `ws-nerf` with its ablations. Both need the 2D executors N0 and Ng of a finished
// `wsnerf train-deblur` folder, named by method_options.executors.

#include <memory>

#include "methods/method_registry.h"

namespace wsnerf {

// UserError that says how to make the executors when method_options lacks them.
std::string ExecutorsFolder(const MethodContext& context, const std::string& method);

std::shared_ptr<TrainerHooks> MakeDeepDeblurRfHooks(const Scene& scene, const TrainerOptions& options,
                                                    const MethodContext& context);
// variant: "full" | "no-world-state" | "no-mamba" | "no-fusion".
std::shared_ptr<TrainerHooks> MakeWsNerfHooks(const std::string& variant, const Scene& scene,
                                              const TrainerOptions& options,
                                              const MethodContext& context);

// The method options as the hooks above read them, every default written out (UserError on an
// unknown key or a bad value); "executors" is kept as given.
Json ResolveDeepDeblurRfOptions(const Json& method_options);
Json ResolveWsNerfOptions(const std::string& variant, const Json& method_options);

}  // namespace wsnerf
