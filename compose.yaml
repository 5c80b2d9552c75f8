# The system across machines: one Zenoh router (the official zenohd) and every service as a
# client of it. On one machine, `nad run` does the same with processes.
#
#   docker compose up router organization vision motion sim recorder
#
# To spread it over machines, run the router where every machine can reach it and set
# NAD_CONNECT=tcp/<router-host>:7447 for the services on the other machines (the same image,
# the same command lines). Inside this file the router listens on the container network only.
x-nad: &nad
  image: nad:latest
  build:
    context: .
    dockerfile_inline: |
      FROM python:3.11-slim
      WORKDIR /nad
      COPY . .
      RUN pip install --no-cache-dir .
  environment:
    NAD_CONNECT: tcp/router:7447
    NAD_MODE: client
  depends_on: [router]
  restart: unless-stopped

services:
  router:
    image: eclipse/zenoh:1.10.2
    command: ["--no-multicast-scouting", "--listen", "tcp/0.0.0.0:7447"]
    ports: ["7447:7447"]

  organization:
    <<: *nad
    command: ["nad-organization", "--sim-time", "--goal", "deliver",
              "--goal-param", "object=green", "--goal-param", "ground=lightblue"]

  vision:
    <<: *nad
    command: ["nad-vision", "--sim-time"]

  motion:
    <<: *nad
    command: ["nad-motion", "--sim-time"]

  sim:
    <<: *nad
    command: ["nad-sim", "--scenario", "task1a", "--rate", "1",
              "--wait-for", "organization,vision,motion,recorder"]

  recorder:
    <<: *nad
    command: ["nad-recorder", "-o", "/data/run.mcap", "--overwrite", "--no-progress"]
    volumes: ["./runs:/data"]

  # On the robot's machine, instead of `sim`:
  # bridge:
  #   <<: *nad
  #   command: ["nad-bridge", "--port", "/dev/ttyUSB0"]
  #   devices: ["/dev/ttyUSB0:/dev/ttyUSB0"]
