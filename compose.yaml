# GENERATED from tools/launch/system.py (python -m nad.tools.launch.system > compose.yaml); a test keeps them equal.
# The system in containers: a router and every service as its client, from one image (Dockerfile).
#
#   docker compose --profile sim --profile record up --exit-code-from sim
#
# The simulator ends when the goal is reached or failed (--until-goal) or after 180 s simulated;
# --exit-code-from then stops the rest, and the recorder finishes runs/run.mcap (a second run, or
# a restarted recorder, writes run-1.mcap: it never overwrites). A service that dies is restarted
# up to 3 times (on-failure:3); the simulator is not restarted. Profiles: sim, robot (bridge +
# camera on the robot's machine), record, console (http://127.0.0.1:8080/?token=$NAD_WEB_TOKEN),
# ros2 (the bus as ROS 2 topics, for zenoh-bridge-ros2dds), composed (organization, vision and
# motion in one process, nad-robot: add --scale organization=0 --scale vision=0 --scale motion=0).
# The router and the console are published on 127.0.0.1 only; to spread the system over machines, publish the
# router where the others reach it and set NAD_CONNECT=tcp/<router-host>:7447 for their services.

name: nad
services:
  router:
    image: nad:latest
    build: .
    command: [nad-router, --listen, 'tcp/0.0.0.0:7447', --log-level, warning]
    restart: on-failure:3
    ports: ['127.0.0.1:7447:7447']
  recorder:
    image: nad:latest
    profiles: [record]
    command: [nad-recorder, --robot, khepera, --log-level, info, -o, /data/run.mcap, --next-free, --no-progress]
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: on-failure:3
    volumes: ['./runs:/data']
  organization:
    image: nad:latest
    command: [nad-organization, --robot, khepera, --log-level, info, --goal, deliver, --goal-param, object=green,
      --goal-param, ground=lightblue]
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: on-failure:3
  vision:
    image: nad:latest
    command: [nad-vision, --robot, khepera, --log-level, info]
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: on-failure:3
  motion:
    image: nad:latest
    command: [nad-motion, --robot, khepera, --log-level, info]
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: on-failure:3
  robot:
    image: nad:latest
    profiles: [composed]
    command: [nad-robot, --robot, khepera, --log-level, info, --organization-goal, deliver, --organization-goal-param,
      object=green, --organization-goal-param, ground=lightblue]
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: on-failure:3
  console:
    image: nad:latest
    profiles: [console]
    command: [nad-console, --robot, khepera, --log-level, info, --port, '8080', --listen, 0.0.0.0, --scenario,
      task1a]
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client, NAD_WEB_TOKEN: '${NAD_WEB_TOKEN:?set
        NAD_WEB_TOKEN (16+ characters) for the console}'}
    depends_on: [router]
    restart: on-failure:3
    ports: ['127.0.0.1:8080:8080']
  camera:
    image: nad:latest
    profiles: [robot]
    command: [nad-camera, --robot, khepera, --log-level, info, --device, '0']
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: on-failure:3
    devices: ['/dev/video0:/dev/video0']
  ros2:
    image: nad:latest
    profiles: [ros2]
    command: [nad-ros2, --robot, khepera, --log-level, info]
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: on-failure:3
  bridge:
    image: nad:latest
    profiles: [robot]
    command: [nad-bridge, --robot, khepera, --log-level, info, --port, /dev/ttyUSB0]
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: on-failure:3
    devices: ['/dev/ttyUSB0:/dev/ttyUSB0']
  sim:
    image: nad:latest
    profiles: [sim]
    command: [nad-sim, --robot, khepera, --log-level, info, --scenario, task1a, --rate, '1.0', --tick,
      '0.045', --duration, '180.0', --until-goal, --camera-every, '1', --wait-for, 'recorder,organization,vision,motion']
    environment: {NAD_CONNECT: 'tcp/router:7447', NAD_MODE: client}
    depends_on: [router]
    restart: 'no'
