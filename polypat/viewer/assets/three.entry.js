export {
  WebGLRenderer, Scene, PerspectiveCamera, OrthographicCamera, Color, Vector2, Vector3, Box3, Sphere,
  BufferGeometry, BufferAttribute, Float32BufferAttribute, Uint32BufferAttribute, Mesh,
  MeshLambertMaterial, MeshBasicMaterial, MeshPhongMaterial, LineSegments, LineBasicMaterial,
  AmbientLight, DirectionalLight, HemisphereLight, Raycaster, DoubleSide, FrontSide, Group, Object3D,
  SRGBColorSpace, REVISION
} from 'three';
export { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
