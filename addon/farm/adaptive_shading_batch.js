// SPDX-License-Identifier: GPL-3.0-or-later
//
// Flamenco 3 custom job type: Adaptive Sample Shading batch renders and jitter checks.
// Copy this file into the Manager's `scripts/` folder. Each chunk of frames is one task running the
// batch tool in the worker's Blender; a last task, once every chunk is done, merges the chunks'
// frames into one stats.json (the same bytes as one full run) and gives the jitter verdict.
// Workers need the add-on's folder (for batch.py and, via ADAPTIVE_SHADING_CORE_PATH or the
// extension's wheel, the core) at `batch_script`.

const JOB_TYPE = {
    label: "Adaptive Sample Shading",
    description: "Batch render with Adaptive Sample Shading, with per-frame stats and an optional jitter check",
    settings: [
        { key: "blender_cmd", type: "string", default: "{blender}", visible: "hidden" },
        { key: "blendfile", type: "string", required: true, eval: "bpy.data.filepath", visible: "web",
          description: "Path of the .blend file to render" },
        { key: "frames", type: "string", required: true, eval: "f'{C.scene.frame_start}-{C.scene.frame_end}'",
          evalInfo: { showLinkButton: true, description: "Scene frame range" },
          description: "Frames to render: '47', '1-30', '3, 5-10, 47-327'" },
        { key: "chunk_size", type: "int32", default: 10, description: "Frames per task" },
        { key: "batch_script", type: "string", subtype: "file_path", required: true,
          description: "addon/batch.py (or the installed extension's batch.py) as the workers see it" },
        { key: "output_dir", type: "string", subtype: "dir_path", required: true,
          description: "Folder for the frames, stats.json, stats.csv and stats.png (one per set of settings)" },
        // Render settings: by default the .blend's own (scene.adaptive_shading); set one to override it.
        { key: "mode", type: "string", default: "file", choices: ["file", "phong", "adaptive_1d", "adaptive_2d"],
          description: "Shading mode ('file': the .blend's own)" },
        { key: "sample_distance", type: "int32", default: 0,
          description: "Sample distance D (0: the .blend's own)" },
        { key: "threshold", type: "float", default: -1.0,
          description: "Threshold t (negative: the .blend's own)" },
        { key: "span", type: "string", default: "file", choices: ["file", "triangle", "surface"],
          description: "Span ('file': the .blend's own)" },
        { key: "reference", type: "bool", default: true, description: "Also render per-pixel Phong: errors and flicker" },
        { key: "resolution_percent", type: "int32", default: 0,
          description: "Override the scene's resolution percentage (0: the scene's own)" },
        { key: "jitter_tolerance", type: "float", default: 0.0,
          description: "Fail the job where a frame's 99th-percentile flicker exceeds this (0: no check)" },
    ],
};

function batchOptions(settings) {
    // Only the settings the job overrides become flags: the rest come from the .blend, as batch.py reads it.
    const options = ["--out", settings.output_dir];
    if (settings.mode !== "file") options.push("--mode", settings.mode);
    if (settings.sample_distance > 0) options.push("--distance", String(settings.sample_distance));
    if (settings.threshold >= 0) options.push("--threshold", String(settings.threshold));
    if (settings.span !== "file") options.push("--span", settings.span);
    if (settings.resolution_percent > 0) {
        options.push("--resolution-percent", String(settings.resolution_percent));
    }
    if (settings.jitter_tolerance > 0) {
        options.push("--jitter-tolerance", String(settings.jitter_tolerance));
    } else if (settings.reference) {
        options.push("--reference");
    }
    return options;
}

function compileJob(job) {
    const settings = job.settings;
    const chunkTasks = [];
    for (const chunk of frameChunker(settings.frames, settings.chunk_size)) {
        const task = author.Task(`adaptive-shading-${chunk}`, "blender");
        task.addCommand(author.Command("blender-render", {
            exe: settings.blender_cmd,
            exeArgs: "",
            // One Blender thread, as slurm.py runs it: Blender 3.x sums smooth normals in an order that
            // depends on thread timing, and chunks must give the bits of a direct run.
            argsBefore: ["-t", "1", "-b"],
            blendfile: settings.blendfile,
            args: ["--python", settings.batch_script, "--", ...batchOptions(settings), "--frames", chunk],
        }));
        job.addTask(task);
        chunkTasks.push(task);
    }
    // Chunks run in any order on any worker; this merge sees every frame record at once.
    const merge = author.Task("adaptive-shading-merge", "blender");
    const mergeArgs = ["-b", "--python", settings.batch_script, "--", "--out", settings.output_dir, "--merge-only"];
    if (settings.jitter_tolerance > 0) {
        mergeArgs.push("--jitter-tolerance", String(settings.jitter_tolerance));
    }
    merge.addCommand(author.Command("exec", { exe: settings.blender_cmd, args: mergeArgs }));
    for (const task of chunkTasks) {
        merge.addDependency(task);
    }
    job.addTask(merge);
}
