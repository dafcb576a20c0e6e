"""The camera in the loop: does the chain keep up at 30 Hz, 640x480, with all five processes running?
(targets: at most 1 % of the frames dropped, image -> features p99 <= 30 ms)

Three parts, each printing its figures:

1. **Cost per frame, one process** -- on one replayed demonstration (every frame of it): rendering the
   webcam image (``SimulatedCamera.render``: markers, lens, blur, noise, JPEG), converting it to a
   ``sensor_msgs/Image`` and serialising/deserialising it (what DDS carries), and perception
   (``PerceptionPipeline.process``: detection, poses, features).
2. **DDS image transport alone** -- a publisher process sends 640x480 images at 30 Hz for a few
   seconds (sensor-data QoS, as the world does), this process receives them: frames lost and
   publish -> arrival latency, for ``mono8`` (300 kB) and ``bgr8`` (900 kB).
3. **The whole chain** -- ``make demo`` through the camera (five node processes over DDS: world with
   its webcam, perception, recorder, learner, executor); while the robot runs the learned tree, the
   demo counts frames in (camera_info), feature frames out and the latency image -> features.

Part 4 (not run by default; ROS-free; 10-30 ms per frame, about 100 s per trash participant when loaded): the new-scene
evaluation through the camera (``bt-learn evaluate --camera``, :mod:`bt_learner_ros.evaluation.camera`)
on a simulated dataset -- the default learner learns from each participant's demonstrations rendered by
the webcam and perceived, and its tree runs in new scenes, undisturbed and perturbed, on perceived
features; beside it the same participants and scenes with exact features.

    scripts/with_env.sh python benchmarks/bench_camera.py [--parts 1,2,3] [--seconds 8]
        [--encodings mono8,bgr8] [--chain-encoding mono8]
        [--participants 0,1,2,3] [--task trash] [--style descend] [--scenes 4]   (part 4)
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def percentiles(values: list[float]) -> str:
    """``p50 X ms, p99 Y ms`` of values in seconds."""
    p50, p99 = np.percentile(np.asarray(values) * 1000.0, [50, 99])
    return f"p50 {p50:6.2f} ms, p99 {p99:6.2f} ms"


def cost_per_frame() -> None:
    import cv2
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import Image

    from bt_learner_ros.nodes.conversions import array_to_image, image_to_array, seconds_to_stamp
    from bt_learner_ros.perception.config import load_camera, load_markers
    from bt_learner_ros.perception.pipeline import PerceptionPipeline
    from bt_learner_ros.perception.webcam import SimulatedCamera
    from bt_learner_ros.simulation.camera import replayed_scenes
    from bt_learner_ros.simulation.tasks import get_task

    cv2.setNumThreads(1)  # one core
    task = get_task("trash")
    camera = load_camera(REPO / "config" / "sim_camera.yaml")
    markers = load_markers(REPO / "config" / "sim_markers_trash.yaml")
    webcam = SimulatedCamera(camera, markers, task.object_names)
    pipeline = PerceptionPipeline(markers, camera)
    scenes = replayed_scenes(task, 3, 0)
    times: dict[str, list[float]] = {"render": [], "image message + (de)serialise": [], "perception": []}
    cpu: dict[str, list[float]] = {key: [] for key in times}  # this process's CPU time: what others running do not add
    for index in range(len(scenes.t)):
        t0, c0 = time.perf_counter(), time.process_time()
        image = np.ascontiguousarray(webcam.render(scenes.positions[index], float(scenes.t[index]))[:, :, 0])
        t1, c1 = time.perf_counter(), time.process_time()
        msg = deserialize_message(serialize_message(array_to_image(image, "mono8", seconds_to_stamp(1.0))), Image)
        pixels = image_to_array(msg)
        t2, c2 = time.perf_counter(), time.process_time()
        pipeline.process(pixels, "mono8", float(scenes.t[index]))
        t3, c3 = time.perf_counter(), time.process_time()
        for key, dt, dc in zip(times, (t1 - t0, t2 - t1, t3 - t2), (c1 - c0, c2 - c1, c3 - c2)):
            times[key].append(dt)
            cpu[key].append(dc)
    total = [sum(parts) for parts in zip(*times.values())]
    total_cpu = [sum(parts) for parts in zip(*cpu.values())]
    print(f"1. cost per 640x480 frame, one core, {len(total)} frames of a replayed demonstration (wall clock; CPU):")
    for key, values in times.items():
        print(f"   {key:32s} {percentiles(values)}; CPU p50 {1000 * np.median(cpu[key]):6.2f} ms")
    print(f"   {'all (one process would manage)':32s} {percentiles(total)} "
          f"-> {1.0 / np.median(total):.0f} frames/s; CPU p50 {1000 * np.median(total_cpu):6.2f} ms "
          f"-> {1.0 / np.median(total_cpu):.0f} frames/s")


def publish_images(encoding: str, seconds: float, topic: str) -> None:
    """The publisher process of part 2: 640x480 images at 30 Hz, stamped with the time of publishing."""
    import rclpy
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    from bt_learner_ros.nodes.conversions import array_to_image

    rclpy.init()
    node = rclpy.create_node("bench_camera_publisher")
    publisher = node.create_publisher(Image, topic, qos_profile_sensor_data)
    channels = 3 if encoding == "bgr8" else 1
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (480, 640, channels), dtype=np.uint8).squeeze()
    deadline = time.monotonic() + 20.0
    while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)  # discovery: send once the subscriber is matched
    time.sleep(0.5)
    end = time.monotonic() + seconds
    next_frame = time.monotonic()
    sent = 0
    while time.monotonic() < end:
        publisher.publish(array_to_image(image, encoding, node.get_clock().now().to_msg()))
        sent += 1
        next_frame += 1.0 / 30.0
        time.sleep(max(0.0, next_frame - time.monotonic()))
    print(sent, flush=True)
    time.sleep(0.5)
    node.destroy_node()
    rclpy.try_shutdown()


def transport(encodings: list[str], seconds: float) -> None:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import qos_profile_sensor_data
    from sensor_msgs.msg import Image

    from bt_learner_ros.nodes.conversions import stamp_to_seconds

    print(f"2. DDS image transport alone, 640x480 at 30 Hz for {seconds:g} s (sensor-data QoS):")
    rclpy.init()
    node = rclpy.create_node("bench_camera_subscriber")
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        for encoding in encodings:
            topic = f"/bench_camera_{os.getpid()}_{encoding}"
            latencies: list[float] = []
            subscription = node.create_subscription(
                Image, topic, lambda m, into=latencies: into.append(time.time() - stamp_to_seconds(m.header.stamp)),
                qos_profile_sensor_data)
            publisher = subprocess.Popen([sys.executable, __file__, "--publisher", encoding, str(seconds), topic],
                                         stdout=subprocess.PIPE, text=True)
            while publisher.poll() is None:
                executor.spin_once(timeout_sec=0.05)
            sent = int((publisher.stdout.read() or "0").split()[-1])
            node.destroy_subscription(subscription)
            lost = sent - len(latencies)
            timing = percentiles(latencies) if latencies else "nothing arrived"
            print(f"   {encoding}: {sent} sent, {len(latencies)} arrived, {lost} lost "
                  f"({100.0 * lost / max(sent, 1):.1f} %), publish -> arrival {timing}")
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


def chain(encoding: str) -> None:
    out = Path(f"/tmp/bench_camera_demo_{os.getpid()}")
    command = [sys.executable, "-m", "bt_learner_ros.demo", "--out", str(out), "--replay-speed", "4",
               "--image-encoding", encoding]
    start = time.monotonic()
    result = subprocess.run(command, capture_output=True, text=True, timeout=400)
    lines = result.stdout.splitlines()
    cost = next((line.split(":", 1)[1].strip() for line in lines if "perception while the robot ran:" in line),
                "no figure (see the demo's output)")
    print(f"3. the whole chain ({encoding}), five processes over DDS, while the robot ran the learned tree:")
    print(f"   {cost}")
    match = re.search(r"(\d+) frames in, .* \(([\d.]+) %\), .* p99 ([\d.]+) ms", cost)
    if match:
        frames, dropped, p99 = int(match.group(1)), float(match.group(2)), float(match.group(3))
        verdict = "meets" if dropped <= 1.0 and p99 <= 30.0 else "MISSES"
        print(f"   {verdict} the targets (<= 1 % dropped, p99 <= 30 ms) over {frames} frames; "
              f"demo: {lines[-1] if lines else '?'} in {time.monotonic() - start:.0f} s")
    else:
        print(result.stdout[-2000:], result.stderr[-2000:])


def through_the_camera(participants: list[int], task: str, style: str, scenes: int) -> None:
    """Part 4: ``bt-learn evaluate --camera`` on a simulated dataset (seed 0) of ``task`` in ``style``."""
    import tempfile

    from bt_learner_ros.data.dataset import read_dataset
    from bt_learner_ros.evaluation.camera import evaluate_through_camera
    from bt_learner_ros.simulation.demonstrations import participant_name, simulate_dataset

    names = [participant_name(p) for p in participants]
    with tempfile.TemporaryDirectory() as tmp:
        simulate_dataset(task, Path(tmp) / task, participants=max(participants) + 1, skill_style=style)
        evaluation = evaluate_through_camera(read_dataset(Path(tmp) / task), participants=names, n_scenes=scenes,
                                             progress=False)
    print(f"4. {task} ({style}), the default learner through the camera against exact features: "
          f"{', '.join(names)} x {scenes} new scenes, each undisturbed and perturbed")
    for m in evaluation.methods:
        print(f"   {m.method.label:18s} exec {m.exec_success:.2f}  exec+p {m.exec_success_perturbed:.2f}  "
              f"livelocks {m.livelocks:.0f}+{m.livelocks_perturbed:.0f}  N_cs {m.n_cs:.2f}  N_nbt {m.n_nbt:.0f}")
    seconds = evaluation.settings["seconds_per_participant"]
    print(f"   seconds per participant: camera {seconds['camera']:.0f} s (rendering and perceiving every frame), "
          f"exact {seconds['exact']:.0f} s")


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--publisher":
        publish_images(sys.argv[2], float(sys.argv[3]), sys.argv[4])
        return
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--parts", default="1,2,3")
    parser.add_argument("--seconds", type=float, default=8.0, help="part 2: seconds per encoding")
    parser.add_argument("--encodings", default="mono8,bgr8", help="part 2")
    parser.add_argument("--chain-encoding", default="mono8", choices=["mono8", "bgr8"], help="part 3")
    parser.add_argument("--participants", default="0,1,2,3", help="part 4: participant numbers from 0")
    parser.add_argument("--task", default="trash", choices=["trash", "stacking", "tidy"], help="part 4")
    parser.add_argument("--style", default="descend", choices=["descend", "lift"], help="part 4: skill style")
    parser.add_argument("--scenes", type=int, default=4, help="part 4: new scenes per participant")
    args = parser.parse_args()
    parts = {p.strip() for p in args.parts.split(",")}
    print(f"load average before: {os.getloadavg()[0]:.2f} (2 cores)")
    if "1" in parts:
        cost_per_frame()
    if "2" in parts:
        transport([e.strip() for e in args.encodings.split(",")], args.seconds)
    if "3" in parts:
        chain(args.chain_encoding)
    if "4" in parts:
        through_the_camera([int(p) for p in args.participants.split(",")], args.task, args.style, args.scenes)
    print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
