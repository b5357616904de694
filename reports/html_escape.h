#pragma once
// Text made safe for the HTML report: markup characters, binary files as data: URIs, and JSON
// inlined into a <script> element.

#include <string>

#include "core/json_config.h"

namespace wsnerf {

// &, <, >, " and ' as character references.
std::string HtmlEscape(const std::string& text);
// Standard Base64 (RFC 4648: '+' and '/', '=' padding), as data: URIs hold it.
std::string Base64Encode(const std::string& bytes);
// JSON text that is safe inside <script type="application/json">: every '<' is written \u003c
// (so no "</script>" can end the element); invalid UTF-8 is replaced, not thrown.
std::string JsonForScript(const Json& value);

}  // namespace wsnerf
