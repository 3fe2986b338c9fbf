#!/usr/bin/env python3
"""Drives `ipp run` with a vehicle in the loop (`flights: {source: online}`) through MAVSDK.

The protocol (README, "A real survey"): `ipp run` writes one JSON line per next pose on its
standard output, `{"next": {"x", "y", "z", "lat", "lon", "alt"}}` (WGS-84 with the run's
`geo`), or `{"done": true}` when the mission is over; it reads one JSON line per image
taken, `{"image": PATH, "lat": .., "lon": .., "alt": ..}` (or `"x", "y", "z"`).

    python3 tools/vehicle_bridge.py --system udp://:14540 --images DIR -- ipp run --config survey.yaml --out runs/survey

An example, not a tested part of the project: it needs `pip install mavsdk`, a vehicle
(or PX4 SITL) and a camera that writes each image into DIR, and it assumes the camera's
newest file after a capture is the image just taken.
"""

import argparse
import asyncio
import json
import pathlib
import sys


async def fly(system_address: str, images: pathlib.Path, command: list[str]) -> int:
    from mavsdk import System  # imported here so that --help works without mavsdk

    drone = System()
    await drone.connect(system_address=system_address)
    async for state in drone.core.connection_state():
        if state.is_connected:
            break
    await drone.action.arm()
    await drone.action.takeoff()

    ipp = await asyncio.create_subprocess_exec(
        *command, stdin=asyncio.subprocess.PIPE, stdout=asyncio.subprocess.PIPE
    )
    while line := await ipp.stdout.readline():
        message = json.loads(line)
        if message.get("done"):
            print("mission over", file=sys.stderr)
            continue
        target = message["next"]
        await drone.action.goto_location(target["lat"], target["lon"], target["alt"], 0.0)
        async for position in drone.telemetry.position():
            if abs(position.latitude_deg - target["lat"]) < 1e-6 and abs(
                position.longitude_deg - target["lon"]
            ) < 1e-6:
                break
        before = set(images.iterdir())
        await drone.camera.take_photo()
        while not (new := set(images.iterdir()) - before):
            await asyncio.sleep(0.2)
        image = max(new, key=lambda p: p.stat().st_mtime)
        taken = {
            "image": str(image),
            "lat": position.latitude_deg,
            "lon": position.longitude_deg,
            "alt": position.absolute_altitude_m,
        }
        ipp.stdin.write((json.dumps(taken) + "\n").encode())
        await ipp.stdin.drain()
    await drone.action.return_to_launch()
    # 3: the images wait for labels; 0: the run is finished (see the README's exit statuses).
    return await ipp.wait()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--system", default="udp://:14540", help="MAVSDK system address")
    parser.add_argument("--images", type=pathlib.Path, required=True, help="where the camera writes its images")
    parser.add_argument("command", nargs="+", help="the ipp command after --")
    args = parser.parse_args()
    return asyncio.run(fly(args.system, args.images, args.command))


if __name__ == "__main__":
    sys.exit(main())
