"""Run every notebook in a folder with the `rust` (evcxr) kernel; exit 1 on the first error."""
import pathlib
import sys
import time

import nbclient
import nbformat

folder = pathlib.Path(sys.argv[1])
books = sorted(folder.glob("*.ipynb")) if len(sys.argv) < 3 else [folder / n for n in sys.argv[2:]]
failed = 0
for path in books:
    nb = nbformat.read(path, as_version=4)
    start = time.time()
    client = nbclient.NotebookClient(nb, kernel_name="rust", timeout=1800, resources={"metadata": {"path": str(folder)}})
    try:
        client.execute()
        status = "ok"
    except nbclient.exceptions.CellExecutionError as e:
        # evcxr reports compile errors as cell output, not in the exception: show them.
        shown = []
        for cell in nb.cells:
            for out in cell.get("outputs", []):
                if out.get("output_type") == "error" or out.get("name") == "stderr":
                    shown.append(out.get("text") or "\n".join(out.get("traceback", [])) or str(out))
        status = "FAILED\n" + str(e) + "\n" + "\n".join(shown)
        failed += 1
    print(f"notebook {path.name}: {status} ({time.time() - start:.0f} s)", flush=True)
print(f"{len(books) - failed} passed, {failed} failed")
sys.exit(1 if failed else 0)
