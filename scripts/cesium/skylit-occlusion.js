// skylit's baked sky light in CesiumJS: a CustomShader that multiplies the
// material's base colour by the occlusion texture (skylit's light map, A),
// so the whole lighting — the sun and Cesium's image-based sky light — is
// darkened where the sky is hidden. CesiumJS 1.148 reads the texture into
// `material.occlusion` but its PBR lighting does not use it (only clearcoat
// reflections do); setting it to 1 afterwards keeps a release that does
// apply it from darkening twice. See docs/cesium.md.
//
//   import { skylitOcclusion } from './skylit-occlusion.js';
//   tileset.customShader = skylitOcclusion(Cesium);

/** The shader text, as the README shows it. */
export const SKYLIT_OCCLUSION_GLSL = `
void fragmentMain(FragmentInput fsInput, inout czm_modelMaterial material) {
  material.diffuse *= material.occlusion;
  material.occlusion = 1.0;
}`;

/** The CustomShader for `tileset.customShader` (or `model.customShader`). */
export function skylitOcclusion(Cesium) {
  return new Cesium.CustomShader({ fragmentShaderText: SKYLIT_OCCLUSION_GLSL });
}
