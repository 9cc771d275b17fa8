// The parts of three.js the fabric viewer uses, gathered on one global
// (window.KNITCAD_THREE) so that a classic <script> -- what a page opened
// from file:// can run -- gets them without ES module imports.
export {
  AmbientLight,
  BackSide,
  BufferAttribute,
  BufferGeometry,
  Color,
  DirectionalLight,
  DoubleSide,
  FrontSide,
  Frustum,
  Group,
  Matrix4,
  LineBasicMaterial,
  LineSegments,
  Mesh,
  MeshBasicMaterial,
  MeshLambertMaterial,
  OrthographicCamera,
  Plane,
  Scene,
  Sphere,
  SRGBColorSpace,
  Vector2,
  Vector3,
  WebGLRenderer,
  REVISION,
} from "three";
export { OrbitControls } from "three/addons/controls/OrbitControls.js";
