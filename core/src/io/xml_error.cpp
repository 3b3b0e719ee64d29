#include "io/xml_error.h"

namespace somato {

std::string describeXmlError(const tinyxml2::XMLDocument& doc) {
  std::string what;
  switch (doc.ErrorID()) {
    case tinyxml2::XML_ERROR_EMPTY_DOCUMENT:
      what = "the document is empty";
      break;
    case tinyxml2::XML_ERROR_MISMATCHED_ELEMENT:
      what = "element is not closed (mismatched end tag)";
      break;
    case tinyxml2::XML_ERROR_PARSING_ATTRIBUTE:
      what = "malformed or duplicated attribute";
      break;
    case tinyxml2::XML_ERROR_PARSING_ELEMENT:
      what = "malformed element";
      break;
    case tinyxml2::XML_ERROR_PARSING_TEXT:
      what = "malformed text";
      break;
    case tinyxml2::XML_ERROR_PARSING_COMMENT:
      what = "malformed comment";
      break;
    case tinyxml2::XML_ERROR_PARSING_CDATA:
      what = "malformed CDATA section";
      break;
    case tinyxml2::XML_ERROR_PARSING_DECLARATION:
      what = "malformed declaration";
      break;
    default:
      what = "malformed XML";
      break;
  }
  // ErrorStr(): "Error=NAME ErrorID=14 (0xe) Line number=2: detail".
  const std::string full = doc.ErrorStr() ? doc.ErrorStr() : "";
  const size_t colon = full.find(": ", full.find("Line number="));
  std::string detail = std::string(doc.ErrorName());
  if (colon != std::string::npos) detail += ", " + full.substr(colon + 2);
  return "XML syntax error: " + what + " (" + detail + ")";
}

}  // namespace somato
