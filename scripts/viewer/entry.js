// The parts of three.js the fabric viewer uses, gathered on one global
// (window.KNITCAD_THREE) so that a classic <script> -- what a page opened
// from file:// can run -- gets them without ES module imports.
export {
  BackSide,
  BufferAttribute,
  BufferGeometry,
  DoubleSide,
  FrontSide,
  Frustum,
  Group,
  LineBasicMaterial,
  LineSegments,
  Matrix4,
  Mesh,
  OrthographicCamera,
  Plane,
  REVISION,
  Scene,
  ShaderMaterial,
  Sphere,
  Vector3,
  WebGLRenderer,
} from "three";
export { OrbitControls } from "three/addons/controls/OrbitControls.js";
