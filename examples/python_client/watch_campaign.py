"""Watches a campaign from Python, as a script of your own would: checks the
coordinator's health, lists its services by server reflection, prints the
campaign's progress until it is done (or for --polls polls), and fetches
the latest encoder.

    python watch_campaign.py --coordinator 127.0.0.1:50051 [--token T]
        [--interval 2] [--polls N] [--encoder-out encoder.safetensors]

The gRPC stubs are generated from the repository's proto/ with grpcio-tools
into a temporary folder on each start (or pass --stubs DIR to keep them).
The token comes from --token or ACTAIM_TOKEN; without one, calls go
unauthenticated (a coordinator started without a token accepts them).
Plaintext only: a coordinator behind TLS needs grpc.ssl_channel_credentials.
"""

import argparse
import hashlib
import importlib
import os
import pathlib
import sys
import tempfile
import time

import grpc
from grpc_health.v1 import health_pb2, health_pb2_grpc
from grpc_reflection.v1alpha.proto_reflection_descriptor_database import (
    ProtoReflectionDescriptorDatabase,
)
from grpc_tools import protoc

PROTO_ROOT = pathlib.Path(__file__).resolve().parents[2] / "proto" / "proto"
PROTO = "actaim/v1/coordinator.proto"


def generate_stubs(out_dir):
    """Runs protoc (from grpcio-tools) on proto/, returns the two modules."""
    include = pathlib.Path(protoc.__file__).parent / "_proto"
    code = protoc.main(
        [
            "protoc",
            f"-I{PROTO_ROOT}",
            f"-I{include}",
            f"--python_out={out_dir}",
            f"--grpc_python_out={out_dir}",
            str(PROTO_ROOT / PROTO),
        ]
    )
    if code != 0:
        sys.exit(f"protoc failed on {PROTO_ROOT / PROTO} (exit {code})")
    sys.path.insert(0, str(out_dir))
    pb = importlib.import_module("actaim.v1.coordinator_pb2")
    rpc = importlib.import_module("actaim.v1.coordinator_pb2_grpc")
    return pb, rpc


def fetch_encoder(stub, pb, metadata, out):
    """The latest encoder, streamed in chunks; returns (version, bytes)."""
    version, data = 0, bytearray()
    for chunk in stub.FetchEncoder(pb.FetchEncoderRequest(version=0), metadata=metadata):
        version = version or chunk.version
        data.extend(chunk.data)
    pathlib.Path(out).write_bytes(data)
    return version, bytes(data)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--coordinator", required=True, help="HOST:PORT")
    p.add_argument("--token", default=os.environ.get("ACTAIM_TOKEN"))
    p.add_argument("--interval", type=float, default=2.0, help="seconds between polls")
    p.add_argument("--polls", type=int, default=0, help="stop after N polls (0: at done)")
    p.add_argument("--encoder-out", help="write the latest encoder here")
    p.add_argument("--stubs", help="generate the stubs here (default: a temporary folder)")
    a = p.parse_args()

    stubs = a.stubs or tempfile.mkdtemp(prefix="actaim-stubs-")
    pb, rpc = generate_stubs(stubs)
    channel = grpc.insecure_channel(a.coordinator)
    metadata = [("authorization", f"Bearer {a.token}")] if a.token else []

    health = health_pb2_grpc.HealthStub(channel).Check(
        health_pb2.HealthCheckRequest(service="actaim.v1.Coordinator"), timeout=10
    )
    print(f"health: {health_pb2.HealthCheckResponse.ServingStatus.Name(health.status)}")
    services = sorted(ProtoReflectionDescriptorDatabase(channel).get_services())
    print(f"services: {', '.join(services)}")

    stub = rpc.CoordinatorStub(channel)
    polls = 0
    while True:
        try:
            s = stub.CampaignStatus(pb.CampaignStatusRequest(), metadata=metadata, timeout=10)
        except grpc.RpcError as e:
            sys.exit(f"CampaignStatus: {e.code().name}: {e.details()}")
        polls += 1
        print(
            f"phase {s.phase}: {s.actions_completed}/{s.actions_total} actions, "
            f"{s.successes} successes, encoder v{s.encoder_version}, {s.workers} workers",
            flush=True,
        )
        if s.phase == "done" or (a.polls and polls >= a.polls):
            break
        time.sleep(a.interval)

    if a.encoder_out:
        try:
            version, data = fetch_encoder(stub, pb, metadata, a.encoder_out)
        except grpc.RpcError as e:
            sys.exit(f"FetchEncoder: {e.code().name}: {e.details()}")
        digest = hashlib.sha256(data).hexdigest()
        print(f"encoder v{version}: {len(data)} bytes, sha256 {digest} -> {a.encoder_out}")


if __name__ == "__main__":
    main()
