# The web viewer (docs/http.md): three.js from the npm registry, bundled by esbuild into
# BUILD/web, where sightline-server --http finds it. Needs Node.js and npm; skipped without them.
option(SIGHTLINE_WEB "Build the web viewer (needs node and npm)" ON)
find_program(SIGHTLINE_NODE node)
find_program(SIGHTLINE_NPM npm)
if(NOT SIGHTLINE_WEB)
  return()
endif()
if(NOT SIGHTLINE_NODE OR NOT SIGHTLINE_NPM)
  message(WARNING "node/npm not found: the web viewer is not built (the HTTP API still is)")
  return()
endif()
set(SIGHTLINE_WEB_DIR ${CMAKE_BINARY_DIR}/web CACHE INTERNAL "the built web viewer")
set(web_src ${CMAKE_CURRENT_SOURCE_DIR})
# npm ci only when the lock file changed; node_modules stays in the source folder (git-ignored).
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/npm-ci.stamp
  COMMAND ${SIGHTLINE_NPM} ci --no-audit --no-fund --loglevel=error
  COMMAND ${CMAKE_COMMAND} -E touch ${CMAKE_CURRENT_BINARY_DIR}/npm-ci.stamp
  DEPENDS ${web_src}/package.json ${web_src}/package-lock.json
  WORKING_DIRECTORY ${web_src}
  COMMENT "npm ci (three.js, esbuild, playwright-core)"
  VERBATIM)
file(GLOB web_sources CONFIGURE_DEPENDS ${web_src}/src/*)
add_custom_command(
  OUTPUT ${SIGHTLINE_WEB_DIR}/index.html ${SIGHTLINE_WEB_DIR}/viewer.js
  COMMAND ${SIGHTLINE_NODE} ${web_src}/build.mjs ${SIGHTLINE_WEB_DIR}
  DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/npm-ci.stamp ${web_src}/build.mjs ${web_sources}
  WORKING_DIRECTORY ${web_src}
  COMMENT "bundling the web viewer into ${SIGHTLINE_WEB_DIR}"
  VERBATIM)
add_custom_target(sightline_web ALL DEPENDS ${SIGHTLINE_WEB_DIR}/index.html)
