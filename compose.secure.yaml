# GENERATED from tools/launch/system.py (python -m nad.tools.launch.system --secure > compose.secure.yaml); a test
# keeps them equal. The secure profile, over compose.yaml: the router listens on mutual TLS only,
# with user/password authentication and access control (deny by default: each user may do exactly
# what its service declares, e.g. only motion puts on nad/khepera/cmd/*; the console is read-only);
# every service shows its own certificate and logs in as its own user, and each container mounts
# its own files only. Make ./secure first (docs/security.md):
#
#   nad secure-bus secure --mtls --files-at /secure --connect tls/router:7447 --listen tls/0.0.0.0:7447
#   # + ca.pem, router.pem (for the names router, localhost, 127.0.0.1), router-key.pem,
#   #   and each user's <user>.pem / <user>-key.pem
#   docker compose -f compose.yaml -f compose.secure.yaml --profile sim up --exit-code-from sim

services:
  router:
    volumes: ['./secure/router.json5:/secure/router.json5:ro', './secure/users.txt:/secure/users.txt:ro',
      './secure/ca.pem:/secure/ca.pem:ro', './secure/router.pem:/secure/router.pem:ro', './secure/router-key.pem:/secure/router-key.pem:ro']
    command: [nad-router, --listen, 'tls/0.0.0.0:7447', --log-level, warning]
    environment: {NAD_ZENOH_CONFIG: /secure/router.json5}
  recorder:
    volumes: ['./secure/recorder.json5:/secure/recorder.json5:ro', './secure/ca.pem:/secure/ca.pem:ro',
      './secure/recorder.pem:/secure/recorder.pem:ro', './secure/recorder-key.pem:/secure/recorder-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/recorder.json5}
  organization:
    volumes: ['./secure/organization.json5:/secure/organization.json5:ro', './secure/ca.pem:/secure/ca.pem:ro',
      './secure/organization.pem:/secure/organization.pem:ro', './secure/organization-key.pem:/secure/organization-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/organization.json5}
  vision:
    volumes: ['./secure/vision.json5:/secure/vision.json5:ro', './secure/ca.pem:/secure/ca.pem:ro', './secure/vision.pem:/secure/vision.pem:ro',
      './secure/vision-key.pem:/secure/vision-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/vision.json5}
  motion:
    volumes: ['./secure/motion.json5:/secure/motion.json5:ro', './secure/ca.pem:/secure/ca.pem:ro', './secure/motion.pem:/secure/motion.pem:ro',
      './secure/motion-key.pem:/secure/motion-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/motion.json5}
  robot:
    volumes: ['./secure/robot.json5:/secure/robot.json5:ro', './secure/ca.pem:/secure/ca.pem:ro', './secure/robot.pem:/secure/robot.pem:ro',
      './secure/robot-key.pem:/secure/robot-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/robot.json5}
  console:
    volumes: ['./secure/console.json5:/secure/console.json5:ro', './secure/ca.pem:/secure/ca.pem:ro',
      './secure/console.pem:/secure/console.pem:ro', './secure/console-key.pem:/secure/console-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/console.json5}
  camera:
    volumes: ['./secure/camera.json5:/secure/camera.json5:ro', './secure/ca.pem:/secure/ca.pem:ro', './secure/camera.pem:/secure/camera.pem:ro',
      './secure/camera-key.pem:/secure/camera-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/camera.json5}
  ros2:
    volumes: ['./secure/ros2.json5:/secure/ros2.json5:ro', './secure/ca.pem:/secure/ca.pem:ro', './secure/ros2.pem:/secure/ros2.pem:ro',
      './secure/ros2-key.pem:/secure/ros2-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/ros2.json5}
  bridge:
    volumes: ['./secure/bridge.json5:/secure/bridge.json5:ro', './secure/ca.pem:/secure/ca.pem:ro', './secure/bridge.pem:/secure/bridge.pem:ro',
      './secure/bridge-key.pem:/secure/bridge-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/bridge.json5}
  sim:
    volumes: ['./secure/sim.json5:/secure/sim.json5:ro', './secure/ca.pem:/secure/ca.pem:ro', './secure/sim.pem:/secure/sim.pem:ro',
      './secure/sim-key.pem:/secure/sim-key.pem:ro']
    environment: {NAD_CONNECT: 'tls/router:7447', NAD_ZENOH_CONFIG: /secure/sim.json5}
