// Private to somato::core: tinyxml2's parse errors in words, for every XML reader (model files,
// .osim, ExternalLoads), so that users see "XML syntax error: the document is empty (...)" and
// not the library's own dump.
#pragma once

#include <tinyxml2.h>

#include <string>

namespace somato {

/// "XML syntax error: <what> (<tinyxml2 error name>, <detail>)" for a document that failed
/// to parse.
std::string describeXmlError(const tinyxml2::XMLDocument& doc);

}  // namespace somato
